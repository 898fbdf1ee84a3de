"""The workflow configuration: validated against the schema, read as typed sections.

* :mod:`cpd.config.validate`: the schema's keys, defaults and names, an object's
  expert recipe;
* :mod:`cpd.config.files`: strict YAML, overlays merged as Snakemake merges them;
* :mod:`cpd.config.sections`: the dataclasses the code reads;
* :mod:`cpd.config.invocation`: what a command line asks for (scale, dry run).

The names below are the package's public face: ``from cpd.config import X``.
"""

from cpd.config.errors import ConfigError
from cpd.config.files import check_config, check_config_files, load_config, read_yaml
from cpd.config.invocation import is_dry_run, misplaced_target, scale_name
from cpd.config.sections import (
    PAPER_DEMO_EPISODES,
    PAPER_TIME_STEP,
    REFERENCE_TIME_STEP,
    Config,
    DemosConfig,
    DistillConfig,
    EvalConfig,
    GaitConfig,
    PhysicsConfig,
    PPOConfig,
    RecordConfig,
    SelectionConfig,
)
from cpd.config.validate import (
    EXPERT_SECTIONS,
    SCHEMA_PATH,
    expert_recipe,
    load_schema,
    merge_overlay,
    recipe_label,
    validate_config,
)

__all__ = [
    "EXPERT_SECTIONS",
    "PAPER_DEMO_EPISODES",
    "PAPER_TIME_STEP",
    "REFERENCE_TIME_STEP",
    "SCHEMA_PATH",
    "Config",
    "ConfigError",
    "DemosConfig",
    "DistillConfig",
    "EvalConfig",
    "GaitConfig",
    "PPOConfig",
    "PhysicsConfig",
    "RecordConfig",
    "SelectionConfig",
    "check_config",
    "check_config_files",
    "expert_recipe",
    "is_dry_run",
    "load_config",
    "load_schema",
    "merge_overlay",
    "misplaced_target",
    "read_yaml",
    "recipe_label",
    "scale_name",
    "validate_config",
]
