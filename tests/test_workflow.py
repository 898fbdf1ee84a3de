"""The Snakemake workflow: lint, dry runs, and the smoke chain end to end (slow)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import REPO, snakemake

from cpd.config import load_config
from cpd.demos import load_demos, read_provenance
from cpd.provenance import sha256_file

SMOKE = "workflow/configs/smoke.yaml"
MANIFEST = "results/manifest.json"
RERUN = str(Path(sys.executable).with_name("rerun"))  # installed by rerun-sdk beside python


def job_counts(output: str) -> dict[str, int]:
    """The ``Job stats`` table of a dry run as {rule: count}."""
    table = output.split("Job stats:", 1)[1].split("total", 1)[0]
    return {m[1]: int(m[2]) for m in re.finditer(r"^(\w+)\s+(\d+)\s*$", table, re.M)}


def test_snakemake_lint_is_clean() -> None:
    result = snakemake(REPO, "--lint")
    assert result.returncode == 0, result.stdout
    assert "Lints for" not in result.stdout


def test_ruff_is_clean() -> None:
    for args in (["check", "."], ["format", "--check", "."]):
        result = subprocess.run(
            [sys.executable, "-m", "ruff", *args], cwd=REPO, capture_output=True, text=True
        )
        assert result.returncode == 0, result.stdout + result.stderr


def test_default_target_dry_run(workflow_copy: Path) -> None:
    result = snakemake(workflow_copy, "-n")
    assert result.returncode == 0, result.stdout
    config = load_config(workflow_copy / "config.yaml")
    objects, seeds = len(config["objects"]), len(config["expert_seeds"])
    counts = job_counts(result.stdout)
    assert counts["train_expert"] == objects * seeds
    for rule in ("select_expert", "sample_demos", "record_rollout"):
        assert counts[rule] == objects
    assert counts["manifest"] == 1


def test_slurm_profile_dry_run_places_jobs(workflow_copy: Path) -> None:
    result = snakemake(workflow_copy, "-n", "--profile", "workflow/profiles/slurm")
    assert result.returncode == 0, result.stdout
    assert job_counts(result.stdout)["train_expert"] == 5 * 20
    assert "runtime=2880" in result.stdout


def part1_outputs(directory: Path) -> list[Path]:
    return sorted(p for p in (directory / "results").rglob("*") if p.is_file())


@pytest.mark.slow
def test_smoke_chain_end_to_end(workflow_copy: Path) -> None:
    """Experts -> selection -> demos -> recordings -> manifest, then what reruns after a change."""
    result = snakemake(workflow_copy, "-j2", MANIFEST, "--configfile", SMOKE, timeout=900)
    assert result.returncode == 0, result.stdout[-5000:]
    results = workflow_copy / "results"
    config = load_config(workflow_copy / SMOKE)
    assert not list(results.glob("experts/*/*.ckpt"))

    for name in config["objects"]:
        selection = json.loads((results / "experts" / name / "selected.json").read_text())
        assert selection["seed"] in config["expert_seeds"]
        assert len(selection["candidates"]) == len(config["expert_seeds"])
        model = results / "experts" / name / "selected_model.zip"
        demos_path = results / "demos" / f"{name}.h5"
        demos = load_demos(demos_path)
        assert demos.n_episodes == config["demos"]["episodes"] and demos.obs.shape[1] == 262
        provenance = read_provenance(demos_path)
        assert provenance["expert_model_sha256"] == sha256_file(model)
        assert provenance["seed"] == config["demos"]["seed"]
        assert {"config_hash", "code_hash", "versions"} <= set(provenance)
        recording = results / "recordings" / f"expert_{name}.rrd"
        assert recording.stat().st_size > 0
        verify = subprocess.run([RERUN, "rrd", "verify", str(recording)], check=False)
        assert verify.returncode == 0

    manifest = json.loads((results / "manifest.json").read_text())["files"]
    made = [p for p in part1_outputs(workflow_copy) if p.name != "manifest.json"]
    assert sorted(manifest) == sorted(str(p.relative_to(workflow_copy)) for p in made)
    for path, entry in manifest.items():
        assert entry["sha256"] == sha256_file(workflow_copy / path)

    start = time.monotonic()
    result = snakemake(workflow_copy, "-n", MANIFEST, "--configfile", SMOKE)
    assert "Nothing to be done" in result.stdout, result.stdout
    assert time.monotonic() - start < 30

    # A distillation setting, and reordered keys, rerun none of these jobs.
    changed = load_config(workflow_copy / SMOKE)
    changed["distill"]["epochs"] += 1
    changed["ppo"] = dict(reversed(changed["ppo"].items()))
    (workflow_copy / "changed.yaml").write_text(json.dumps(changed))
    result = snakemake(workflow_copy, "-n", MANIFEST, "--configfile", "changed.yaml")
    assert "Nothing to be done" in result.stdout, result.stdout

    # More demo episodes rerun demos (and the manifest), but no expert.
    changed["demos"]["episodes"] += 1
    (workflow_copy / "changed.yaml").write_text(json.dumps(changed))
    result = snakemake(workflow_copy, "-n", MANIFEST, "--configfile", "changed.yaml")
    counts = job_counts(result.stdout)
    assert counts == {"sample_demos": 2, "manifest": 1}, result.stdout

    # A PPO setting reruns every expert and everything downstream.
    changed["ppo"]["learning_rate"] = 3e-4
    (workflow_copy / "changed.yaml").write_text(json.dumps(changed))
    counts = job_counts(
        snakemake(workflow_copy, "-n", MANIFEST, "--configfile", "changed.yaml").stdout
    )
    assert counts["train_expert"] == 4 and counts["record_rollout"] == 2


def test_readme_front_door_matches_ci() -> None:
    readme = (REPO / "README.md").read_text()
    first_block = readme.split("```bash\n", 1)[1].split("```", 1)[0]
    run, test = first_block.strip().splitlines()
    assert run.endswith("snakemake -j2 results/tables/cpd_M100.csv") and ".venv" in run
    assert test.endswith("pytest")
    assert test in (REPO / ".ci" / "run").read_text().splitlines()
