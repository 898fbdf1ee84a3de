"""The one error of the configuration: a message that names the key and value."""


class ConfigError(ValueError):
    """A configuration that the workflow would reject; the message names the key and value."""
