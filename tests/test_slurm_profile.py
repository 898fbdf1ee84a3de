"""The cluster profile sets every rule's runtime and memory itself (fast, no Slurm needed).

A ``--default-resources`` on the command line (partition, account) replaces
the profile's whole ``default-resources``; a rule without its own
``set-resources`` entry would then be submitted without ``--time``.
"""

from __future__ import annotations

import re
from pathlib import Path

import yaml
from conftest import REPO

from cpd.attempts import slurm_minutes

PROFILE = REPO / "workflow" / "profiles" / "slurm" / "config.yaml"


def rules() -> set[str]:
    """Every rule of workflow/rules/*.smk (the paper config's DAG draws on all of them)."""
    names = set()
    for path in sorted((REPO / "workflow" / "rules").glob("*.smk")):
        names |= set(re.findall(r"^rule (\w+):", path.read_text(), flags=re.MULTILINE))
    return names


def profile() -> dict:
    return yaml.safe_load(PROFILE.read_text())


def test_every_rule_has_its_runtime_and_memory_in_the_profile() -> None:
    resources = profile()["set-resources"]
    assert rules(), "no rules found"
    missing = {
        rule: sorted({"runtime", "mem_mb"} - set(resources.get(rule, {}))) for rule in rules()
    }
    assert not {rule: keys for rule, keys in missing.items() if keys}
    assert not set(resources) - rules(), "set-resources for rules that do not exist"


def test_runtimes_are_minutes_slurm_accepts() -> None:
    for rule, values in profile()["set-resources"].items():
        runtime = values["runtime"]
        assert isinstance(runtime, int) and runtime > 0, rule
        assert slurm_minutes(str(runtime)) == runtime


def test_retries_cover_an_expert_in_slices() -> None:
    """The attempts give an expert the slowest wall time measured (86 h, see the profile).

    Each slice loses at most 1.25 updates and 5 minutes at its end: 166 min at
    that wall time (an update of 100k steps took up to 129 min there).
    """
    data = profile()
    attempts = data["retries"] + 1
    assert attempts * (data["set-resources"]["train_expert"]["runtime"] - 166) >= 86 * 60


def test_the_profile_names_its_config() -> None:
    data = profile()
    assert data["configfile"] == "workflow/configs/paper.yaml"
    assert (REPO / data["configfile"]).is_file()


def test_rule_names_match_snakemake(tmp_path: Path) -> None:
    """The regex agrees with Snakemake's own list for the paper config (not slow: no DAG)."""
    from conftest import copy_workflow, snakemake

    workflow = copy_workflow(tmp_path)
    listed = snakemake(workflow, "--list-rules", "--configfile", "workflow/configs/paper.yaml")
    assert listed.returncode == 0, listed.stdout[-3000:]
    names = {line.strip() for line in listed.stdout.splitlines() if re.fullmatch(r"\s*\w+", line)}
    assert rules() <= names and names - rules() <= {"all"}
