"""Validation against the schema: keys, defaults, strict numbers, strategy names, recipes.

The JSON schema in ``workflow/schemas/config.schema.yaml`` is the single source
of keys, defaults and allowed names; Snakemake validates ``config`` with it and
:func:`validate_config` does the same from Python, then builds the typed
sections (:mod:`cpd.config.sections`), which add the checks a schema cannot
express.
"""

from __future__ import annotations

import copy
import difflib
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any

import jsonschema
import yaml

from cpd.config.errors import ConfigError
from cpd.config.sections import Config

SCHEMA_PATH = Path(__file__).resolve().parents[2] / "workflow" / "schemas" / "config.schema.yaml"


def load_schema(path: Path = SCHEMA_PATH) -> dict[str, Any]:
    """The config JSON schema (YAML)."""
    if not path.is_file():
        raise ConfigError(f"config schema not found at {path}; run from a checkout of the repo")
    with open(path) as handle:
        return yaml.safe_load(handle)


def _is_integer(checker: Any, instance: Any) -> bool:
    """A whole number written as one: ``1.0`` and ``True`` are not integers here."""
    return isinstance(instance, int) and not isinstance(instance, bool)


def _is_number(checker: Any, instance: Any) -> bool:
    return isinstance(instance, int | float) and not isinstance(instance, bool)


def _with_defaults(validator_class: type) -> type:
    """A validator class that fills in ``default`` values while validating, as Snakemake does.

    Its integers are strict: JSON Schema counts ``1.0`` as an integer, but a
    float where a count belongs reruns jobs or crashes them later (``M100.0``).
    """
    validate_properties = validator_class.VALIDATORS["properties"]
    type_checker = validator_class.TYPE_CHECKER.redefine_many(
        {"integer": _is_integer, "number": _is_number}
    )

    def set_defaults(validator, properties, instance, schema) -> Iterator:
        if isinstance(instance, dict):
            for name, subschema in properties.items():
                if "default" in subschema:
                    instance.setdefault(name, copy.deepcopy(subschema["default"]))
        yield from validate_properties(validator, properties, instance, schema)

    return jsonschema.validators.extend(
        validator_class, {"properties": set_defaults}, type_checker=type_checker
    )


def _describe(error: jsonschema.ValidationError) -> str:
    where = ".".join(str(part) for part in error.absolute_path) or "<top level>"
    message = error.message
    if error.validator == "additionalProperties" and isinstance(error.instance, dict):
        known = list(error.schema.get("properties", {}))
        hints = [
            f"{key!r}: did you mean {close[0]!r}?"
            for key in error.instance
            if key not in known and (close := difflib.get_close_matches(str(key), known, 1))
        ]
        valid = f" (valid keys: {', '.join(known)})" if known else ""
        message = "; ".join([message + valid, *hints])
    return f"{where}: {message}"


def _check_strategies(config: Mapping[str, Any], source: str) -> None:
    """Every configured strategy is in the registry, with the config's own strategy files."""
    from cpd.distill.plugins import load_strategy_modules  # code hash: checks only
    from cpd.distill.strategies import STRATEGIES  # code hash: checks only

    try:
        load_strategy_modules(config["strategy_modules"])
    except (OSError, ImportError, ValueError, TypeError) as error:
        raise ConfigError(f"invalid {source}:\n  strategy_modules: {error}") from None
    valid = [name for name in STRATEGIES if name != "Joint"]
    for index, name in enumerate(config["strategies"]):
        if name not in valid:
            raise ConfigError(
                f"invalid {source}:\n  strategies.{index}: {name!r} is not one of {valid}"
                " (a strategy of your own: strategy_modules, docs/extending.md)"
            )


def validate_config(data: Mapping[str, Any], source: str = "config") -> dict[str, Any]:
    """A validated deep copy of ``data`` with schema defaults filled in.

    Raises :class:`ConfigError` listing every violation as ``key.path: message``.
    """
    schema = load_schema()
    validator = _with_defaults(jsonschema.Draft202012Validator)(schema)
    config = copy.deepcopy(dict(data))
    errors = sorted(validator.iter_errors(config), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        details = "\n  ".join(_describe(error) for error in errors)
        raise ConfigError(f"invalid {source}:\n  {details}")
    Config.from_dict(config)
    _check_strategies(config, source)
    for name in config.get("expert_overrides", {}):
        if name not in config["objects"]:
            raise ConfigError(
                f"invalid {source}:\n  expert_overrides.{name}: not one of objects "
                f"{config['objects']}"
            )
        recipe = expert_recipe(config, name)
        errors = sorted(
            validator.iter_errors(recipe), key=lambda e: list(map(str, e.absolute_path))
        )
        if errors:
            details = "\n  ".join(_describe(error) for error in errors)
            raise ConfigError(f"invalid {source}, expert_overrides.{name} merged:\n  {details}")
        try:
            Config.from_dict(recipe)
        except ConfigError as error:
            raise ConfigError(f"{source}, expert_overrides.{name}: {error}") from None
    return config


def recipe_label(recipe: Mapping[str, Any]) -> str:
    """An expert recipe in words, for the experts table: method, budget, training physics."""
    steps = recipe["ppo"]["total_timesteps"]
    if recipe["expert_method"] == "gait_residual":
        gait = recipe["gait"]
        label = (
            f"gait {gait['period']} steps ({gait['generations']} x {gait['popsize']} CMA-ES)"
            f" + PPO residual {steps:,} steps"
        )
    else:
        label = f"PPO {steps:,} steps"
    return f"{label}, substep {recipe['physics']['bullet_time_step']:g} s"


EXPERT_SECTIONS = ("gait", "ppo", "physics")
"""The sections an object's expert recipe may override (beside ``expert_method``)."""


def expert_recipe(config: Mapping[str, Any], object_name: str) -> dict[str, Any]:
    """The config an object's experts train with: ``expert_overrides[object_name]`` merged
    over ``config`` (a validated config; the result has no overrides of its own)."""
    override = config.get("expert_overrides", {}).get(object_name, {})
    recipe = copy.deepcopy({k: v for k, v in config.items() if k != "expert_overrides"})
    if "expert_method" in override:
        recipe["expert_method"] = override["expert_method"]
    for section in EXPERT_SECTIONS:
        merge_overlay(recipe[section], override.get(section, {}))
    return recipe


def merge_overlay(base: dict[str, Any], overlay: Mapping[str, Any]) -> None:
    """Snakemake's ``--configfile`` update: nested mappings merge, other values replace."""
    for key, value in overlay.items():
        if isinstance(value, Mapping) and isinstance(base.get(key), dict):
            merge_overlay(base[key], value)
        else:
            base[key] = copy.deepcopy(value)
