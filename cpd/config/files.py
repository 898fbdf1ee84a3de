"""Config files: strict YAML, overlays merged as Snakemake merges them, then validated."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import yaml

from cpd.config.errors import ConfigError
from cpd.config.validate import merge_overlay, validate_config


class _StrictLoader(yaml.SafeLoader):
    """YAML that refuses a key written twice in one mapping (PyYAML keeps the last)."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: dict[Any, yaml.Mark] = {}
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            if key in seen:
                raise yaml.constructor.ConstructorError(
                    None,
                    None,
                    f"duplicate key {key!r} (first at line {seen[key].line + 1})",
                    key_node.start_mark,
                )
            seen[key] = key_node.start_mark
        return super().construct_mapping(node, deep=deep)


def read_yaml(path: str | Path) -> Any:
    """Parse a YAML file strictly; errors name the file, line and column."""
    path = Path(path)
    try:
        with open(path) as handle:
            return yaml.load(handle, Loader=_StrictLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
        raise ConfigError(f"{where}: {error.problem or error}") from None
    except yaml.YAMLError as error:
        raise ConfigError(f"{path}: {error}") from None


def check_config_files(paths: Iterable[str | Path]) -> None:
    """Parse every config file strictly (duplicate keys, syntax) before Snakemake uses them.

    Snakemake's own loader keeps the last of two equal keys without a word.
    """
    for path in paths:
        if Path(path).is_file():
            data = read_yaml(path)
            if not isinstance(data, dict):
                # Snakemake refuses these too, with a message that names no file.
                got = "nothing (an empty file)" if data is None else f"a {type(data).__name__}"
                raise ConfigError(
                    f"{path}: expected a mapping of sections (key: value), got {got}; "
                    "Snakemake refuses a config file without keys at top level"
                )


def check_config(paths: Sequence[str | Path]) -> dict[str, Any]:
    """Check config files as the workflow merges them (``config.yaml``, then overlays).

    Each file is parsed strictly (errors name file, line and column), then the
    merged config is validated; returns it. ``cpd check-config`` runs this:
    Snakemake reads ``--configfile`` overlays before any workflow code runs, and
    its own message for a broken one names no file.
    """
    merged: dict[str, Any] = {}
    for path in paths:
        if not Path(path).is_file():
            raise ConfigError(f"{path}: no such config file")
        check_config_files([path])
        merge_overlay(merged, read_yaml(path) or {})
    return validate_config(merged, source=" + ".join(map(str, paths)))


def load_config(path: str | Path) -> dict[str, Any]:
    """Read a YAML config file and validate it (see :func:`validate_config`)."""
    path = Path(path)
    data = read_yaml(path) or {}
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections, got {type(data).__name__}")
    return validate_config(data, source=str(path))
