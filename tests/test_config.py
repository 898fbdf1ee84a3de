"""The config schema and cpd.config: good configs pass, each bad case is named, registries agree."""

from __future__ import annotations

import re
import typing
from pathlib import Path

import pytest
import yaml
from conftest import REPO, snakemake

import cpd.sim
from cpd.cli import main as cli_main
from cpd.config import (
    Config,
    ConfigError,
    PPOConfig,
    check_config,
    expert_recipe,
    load_config,
    load_schema,
    misplaced_target,
    read_yaml,
    recipe_label,
    scale_name,
    validate_config,
)
from cpd.distill.losses import LOSSES
from cpd.distill.strategies import Priority
from cpd.distill.trainer import OPTIMIZERS
from cpd.sim.reward import REWARDS

CONFIG_FILES = ["config.yaml", "workflow/configs/smoke.yaml", "workflow/configs/paper.yaml"]

# (overrides, text the error must contain)
BAD_CONFIGS = {
    "unknown object": ({"objects": ["cube", "sphere"]}, "'sphere'"),
    "repeated object": ({"objects": ["cube", "cube"]}, "objects"),
    "unknown strategy": ({"strategies": ["Naive", "ReplayXY"]}, "strategies.1: 'ReplayXY'"),
    "Joint as a strategy": ({"strategies": ["Joint"]}, "strategies.0: 'Joint' is not one of"),
    "missing strategy file": ({"strategy_modules": ["nowhere.py"]}, "nowhere.py: no such file"),
    "unknown loss": ({"losses": ["mse", "l1"]}, "'l1'"),
    "empty seed list": ({"expert_seeds": []}, "expert_seeds"),
    "zero runs": ({"runs": 0}, "runs"),
    "zero memory size": ({"memory_sizes": [100, 0]}, "memory_sizes.1"),
    "negative memory size": ({"memory_sizes": [-10]}, "memory_sizes.0"),
    "unknown top-level key": ({"epochs": 3}, "'epochs' was unexpected"),
    "unknown nested key": ({"ppo": {"lr": 0.1}}, "'lr' was unexpected"),
    "unknown reward": ({"physics": {"reward": "dense"}}, "'dense'"),
    "string number": ({"ppo": {"learning_rate": "1e-3"}}, "ppo.learning_rate"),
    "budget not whole rollouts": ({"ppo": {"total_timesteps": 2500}}, "ppo.total_timesteps"),
    "float episodes": ({"eval": {"episodes": 1.0}}, "eval.episodes: 1.0 is not of type 'integer'"),
    "float demos": ({"demos": {"episodes": 2.0}}, "demos.episodes"),
    "float budget": ({"ppo": {"total_timesteps": 200.0}}, "ppo.total_timesteps"),
    "float memory size": ({"memory_sizes": [100.0]}, "memory_sizes.0"),
    "float seed": ({"expert_seeds": [0, 1.0]}, "expert_seeds.1"),
    "boolean count": ({"runs": True}, "runs: True is not of type 'integer'"),
    "boolean number": ({"distill": {"lr": True}}, "distill.lr"),
    "odd replay batch": (
        {"distill": {"batch_size": 101}},
        "distill.batch_size: 101 is not a multiple of 2",
    ),
}


@pytest.mark.parametrize("path", CONFIG_FILES)
def test_shipped_configs_are_valid(path: str) -> None:
    config = Config.from_dict(load_config(REPO / path))
    assert config.objects and config.expert_seeds


def test_defaults_fill_every_section() -> None:
    config = validate_config({})
    schema = load_schema()
    assert set(config) == set(schema["properties"])
    assert config["objects"] == ["cube", "rect", "bunny", "cross", "teddy"]
    assert config["ppo"]["learning_rate"] == 1e-3 and config["ppo"]["batch_size"] == 100


def test_validation_does_not_touch_its_input() -> None:
    data = {"ppo": {"n_steps": 1000, "eval_every": 1000, "total_timesteps": 1000}}
    validate_config(data)
    assert data == {"ppo": {"n_steps": 1000, "eval_every": 1000, "total_timesteps": 1000}}


@pytest.mark.parametrize("case", BAD_CONFIGS, ids=list(BAD_CONFIGS))
def test_bad_config_is_rejected_naming_the_value(case: str) -> None:
    overrides, expected = BAD_CONFIGS[case]
    with pytest.raises(ConfigError) as error:
        validate_config(overrides)
    assert expected in str(error.value)


def test_load_config_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump({"runs": 0}))
    with pytest.raises(ConfigError, match=r"bad\.yaml"):
        load_config(path)


def test_ppo_rollout_checks() -> None:
    base = validate_config({})["ppo"]
    assert PPOConfig.from_dict(base).rollout_steps == base["n_steps"] * base["n_envs"]
    with pytest.raises(ConfigError, match="batch_size"):
        PPOConfig.from_dict({**base, "n_steps": 50, "eval_every": 50, "total_timesteps": 100})
    with pytest.raises(ConfigError, match="missing keys"):
        PPOConfig.from_dict({"n_steps": 100})


def _enum(schema: dict, *path: str) -> list[str]:
    node = schema
    for key in path:
        node = node[key]
    return node["enum"]


def test_schema_names_equal_code_registries() -> None:
    schema = load_schema()
    assert _enum(schema, "$defs", "object") == list(cpd.sim.OBJECT_NAMES)
    assert _enum(schema, "$defs", "loss") == list(LOSSES)
    assert _enum(schema, "properties", "physics", "properties", "reward") == list(REWARDS)
    assert _enum(schema, "properties", "distill", "properties", "optimizer") == list(OPTIMIZERS)
    priority = _enum(schema, "properties", "distill", "properties", "priority")
    assert priority == list(typing.get_args(Priority))


@pytest.mark.parametrize(
    "case",
    ["unknown object", "unknown top-level key", "budget not whole rollouts", "float memory size"],
)
def test_snakemake_rejects_bad_config_before_any_job(workflow_copy: Path, case: str) -> None:
    overrides, expected = BAD_CONFIGS[case]
    config = validate_config({})
    for key, value in overrides.items():
        config[key] = {**config[key], **value} if isinstance(value, dict) else value
    (workflow_copy / "bad.yaml").write_text(yaml.safe_dump(config))
    result = snakemake(workflow_copy, "-n", "--configfile", "bad.yaml")
    assert result.returncode != 0
    assert expected in result.stdout
    assert "Job stats" not in result.stdout and "Traceback" not in result.stdout


def test_a_misspelt_key_gets_did_you_mean() -> None:
    with pytest.raises(ConfigError) as error:
        validate_config({"ppo": {"total_timestep": 5}})
    assert "'total_timestep': did you mean 'total_timesteps'?" in str(error.value)
    assert "valid keys: total_timesteps, n_envs" in str(error.value)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("ppo:\n\ttotal_timesteps: 5\n", "overlay.yaml:2:1: found character '\\t'"),
        ("- runs\n- 3\n", "overlay.yaml: expected a mapping of sections (key: value), got a list"),
        ("runs: 2\nruns: 3\n", "overlay.yaml:2:1: duplicate key 'runs'"),
        ("", "overlay.yaml: expected a mapping of sections (key: value), got nothing"),
        ("# only a comment\n", "got nothing (an empty file)"),
        ("3\n", "got a int; Snakemake refuses a config file without keys at top level"),
        ("eval:\n  episods: 3\n", "'episods': did you mean 'episodes'?"),
    ],
)
def test_check_config_names_the_overlay_and_line(
    tmp_path: Path, monkeypatch, capsys, text: str, message: str
) -> None:
    """Snakemake reads overlays before the workflow runs and names no file; this does."""
    monkeypatch.chdir(REPO)
    overlay = tmp_path / "overlay.yaml"
    overlay.write_text(text)
    assert cli_main(["check-config", str(overlay)]) == 1
    assert message in capsys.readouterr().err


def test_check_config_merges_overlays_as_snakemake_does(monkeypatch, capsys) -> None:
    monkeypatch.chdir(REPO)
    assert cli_main(["check-config", "workflow/configs/smoke.yaml"]) == 0
    assert "scale smoke, results_dir results-smoke" in capsys.readouterr().out
    merged = check_config(["config.yaml", "workflow/configs/smoke.yaml"])
    assert merged == load_config_merged(["config.yaml", "workflow/configs/smoke.yaml"])


def load_config_merged(paths: list[str]) -> dict:
    """The merge Snakemake does, by its own function, for comparison."""
    from snakemake.utils import update_config

    merged: dict = {}
    for path in paths:
        update_config(merged, yaml.safe_load(Path(path).read_text()) or {})
    return validate_config(merged)


def test_duplicate_yaml_key_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "dup.yaml"
    path.write_text("eval:\n  episodes: 2\n  episodes: 3\n")
    with pytest.raises(
        ConfigError, match=r"dup.yaml:3:3: duplicate key 'episodes' \(first at line 2\)"
    ):
        load_config(path)


def test_yaml_syntax_error_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "broken.yaml"
    path.write_text("runs: 2\nobjects: [cube\n")
    with pytest.raises(ConfigError, match=r"broken.yaml:3:1: expected ','"):
        load_config(path)


def test_workflow_refuses_duplicate_keys_before_planning(workflow_copy: Path) -> None:
    (workflow_copy / "dup.yaml").write_text("runs: 2\nruns: 3\n")
    result = snakemake(workflow_copy, "-n", "--configfile", "dup.yaml")
    assert result.returncode != 0
    assert "dup.yaml:2:1: duplicate key 'runs'" in result.stdout
    assert "Job stats" not in result.stdout


def test_a_target_of_another_scale_names_the_config_that_makes_it() -> None:
    smoke = misplaced_target(
        ["-n", "results-smoke/tables/cpd_M100.csv"], "results", ["config.yaml"]
    )
    assert smoke is not None and "put --configfile workflow/configs/smoke.yaml" in smoke
    default = misplaced_target(["results/tables/cpd_M100.csv"], "results-smoke", ["config.yaml"])
    assert default is not None and "drop the --configfile" in default
    assert misplaced_target(["results/tables/cpd_M100.csv", "-j2"], "results", []) is None


def test_scale_is_named_by_the_results_tree_not_the_file_name() -> None:
    assert scale_name("results") == "default"
    assert scale_name("results-smoke") == "smoke"
    assert scale_name("results-paper") == "paper"
    assert scale_name("/scratch/me/results-paper") == "paper"
    assert scale_name("mine") == "mine"


def _with_overrides(overrides: dict) -> dict:
    base = read_yaml(REPO / "config.yaml")
    return {**base, "expert_overrides": overrides}


def test_expert_overrides_merge_per_object_and_leave_the_rest() -> None:
    overrides = {"cube": {"expert_method": "ppo", "ppo": {"total_timesteps": 1_000_000}}}
    config = validate_config(_with_overrides(overrides))
    cube, rect = expert_recipe(config, "cube"), expert_recipe(config, "rect")
    assert cube["expert_method"] == "ppo" and cube["ppo"]["total_timesteps"] == 1_000_000
    assert cube["ppo"]["n_steps"] == config["ppo"]["n_steps"]  # merged, not replaced
    assert rect["expert_method"] == "gait_residual" and rect["ppo"] == config["ppo"]
    assert recipe_label(cube) == "PPO 1,000,000 steps, substep 0.0004 s"
    assert recipe_label(rect).startswith("gait 40 steps (10 x 10 CMA-ES) + PPO residual 40,000")


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        ({"sphere": {"expert_method": "ppo"}}, "expert_overrides.sphere: not one of objects"),
        ({"cube": {"ppo": {"total_timestep": 5}}}, "did you mean 'total_timesteps'?"),
        ({"cube": {"physics": {"gait_clock": []}}}, "expert_overrides.cube.physics"),
        ({"cube": {"gait": {"period": 20}}}, "expert_overrides.cube: "),  # 20 not in the clock
        ({"cube": {"method": "ppo"}}, "method"),
    ],
)
def test_bad_expert_overrides_are_errors(overrides: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=re.escape(message)):
        validate_config(_with_overrides(overrides))


def test_an_override_changes_only_that_objects_expert_jobs(workflow_copy: Path) -> None:
    overlay = workflow_copy / "override.yaml"
    overlay.write_text("expert_overrides:\n  cube: {expert_method: ppo}\n")
    configs = ["--configfile", "workflow/configs/smoke.yaml", "override.yaml"]
    result = snakemake(workflow_copy, "-n", "results-smoke/tables/experts.csv", *configs)
    assert result.returncode == 0, result.stdout[-3000:]
    counts = {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", result.stdout, re.M)}
    assert counts["search_gait"] == 2 and counts["train_expert"] == 4  # rect's gaits only


@pytest.mark.parametrize(
    "overlay", sorted(p.name for p in (REPO / "workflow/configs").glob("*.yaml"))
)
def test_every_shipped_overlay_merges_into_a_valid_config(overlay: str) -> None:
    merged = check_config([REPO / "config.yaml", REPO / "workflow/configs" / overlay])
    for name in merged["expert_overrides"]:
        assert name in merged["objects"]
