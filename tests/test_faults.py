"""Fault drills on real smoke runs: after each fault the ordinary command gives the
uninterrupted run's table (the shared smoke tree's), byte for byte, or a message that
says what to do (slow)."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
import torch
import yaml
from conftest import SMOKE, SMOKE_RESULTS, SNAKEMAKE, copy_workflow, snakemake

from cpd.experts.select import load_expert
from cpd.store.cache import CACHE_ENV

TABLE = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"
pytestmark = pytest.mark.slow


def build(directory: Path, *extra: str) -> subprocess.CompletedProcess:
    return snakemake(directory, "-j2", TABLE, "--configfile", SMOKE, *extra, timeout=1500)


def clone(reference: Path, tmp_path: Path) -> Path:
    """A copy of the finished tree, Snakemake's metadata included."""
    target = tmp_path / "tree"
    shutil.copytree(reference, target, symlinks=True)
    return target


def kill_when(directory: Path, ready, timeout: float = 900) -> None:
    """Start the build in its own process group; kill -9 the group once ``ready()``."""
    process = subprocess.Popen(
        [*SNAKEMAKE, "-j2", TABLE, "--configfile", SMOKE],
        cwd=directory,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, CACHE_ENV: "off"},
        start_new_session=True,
    )
    deadline = time.monotonic() + timeout
    try:
        while not ready():
            assert process.poll() is None, "the build ended before the fault"
            assert time.monotonic() < deadline, "the fault point was never reached"
            time.sleep(0.2)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def recover(directory: Path) -> subprocess.CompletedProcess:
    """What the README says after a crash: unlock, then the same command."""
    assert snakemake(directory, "--unlock", "--configfile", SMOKE).returncode == 0
    result = build(directory)
    if "--rerun-incomplete" in result.stdout:
        result = build(directory, "--rerun-incomplete")
    return result


def assert_same_table(directory: Path, reference: Path) -> None:
    assert (directory / TABLE).read_bytes() == (reference / TABLE).read_bytes()


def test_kill_during_an_expert_resumes_it_to_the_same_expert(
    request: pytest.FixtureRequest, tmp_path: Path
):
    """Killed between the two rollouts of the smoke budget (200 steps, a checkpoint per
    rollout of 100); the uninterrupted run is the shared smoke tree, asked for only after
    the drill, so the drill runs beside its build."""
    directory = copy_workflow(tmp_path)
    budget = yaml.safe_load((directory / SMOKE).read_text())["ppo"]["total_timesteps"]
    pointer = directory / SMOKE_RESULTS / "experts" / "rect" / "seed1.ckpt" / "latest.json"

    def half_way() -> bool:
        try:
            return 0 < json.loads(pointer.read_text())["steps"] < budget
        except (OSError, ValueError):
            return False

    kill_when(directory, half_way)
    result = recover(directory)
    assert result.returncode == 0, result.stdout[-4000:]
    log = (directory / "logs" / "smoke" / "train_expert" / "rect" / "seed1.log").read_text()
    resumed = re.search(rf"training rect seed 1 from step (\d+) to {budget}", log)
    assert resumed and int(resumed[1]) > 0, log[-2000:]
    reference = request.getfixturevalue("smoke_tree")
    expert = f"{SMOKE_RESULTS}/experts/rect/seed1/final_model.zip"
    resumed_weights = load_expert(directory / expert).policy.state_dict()
    for name, value in load_expert(reference / expert).policy.state_dict().items():
        assert torch.equal(resumed_weights[name], value), name  # zips hold timestamps
    assert_same_table(directory, reference)


def test_kill_during_distillation_then_the_ordinary_command(smoke_tree: Path, tmp_path: Path):
    directory = clone(smoke_tree, tmp_path)
    shutil.rmtree(directory / SMOKE_RESULTS / "cpd")
    logs = directory / "logs" / "smoke" / "distill"
    shutil.rmtree(logs)

    def distilling() -> bool:
        return logs.is_dir() and any(logs.rglob("*.log"))

    kill_when(directory, distilling)
    result = recover(directory)
    assert result.returncode == 0, result.stdout[-4000:]
    assert_same_table(directory, smoke_tree)


def test_a_table_whose_runs_are_gone_is_rebuilt(smoke_tree: Path, tmp_path: Path):
    """As after distillation jobs that all failed (and removed their outputs)."""
    directory = clone(smoke_tree, tmp_path)
    shutil.rmtree(directory / SMOKE_RESULTS / "cpd")
    dry = snakemake(directory, "-n", TABLE, "--configfile", SMOKE)
    assert f"{TABLE}: made from inputs that are gone; a real run would move it" in dry.stdout
    assert (directory / TABLE).is_file()  # the dry run moved nothing
    result = build(directory)
    assert result.returncode == 0, result.stdout[-4000:]
    assert_same_table(directory, smoke_tree)


def test_truncated_demonstrations_are_named_then_rebuilt(smoke_tree: Path, tmp_path: Path):
    directory = clone(smoke_tree, tmp_path)
    demos = directory / SMOKE_RESULTS / "demos" / "cube.h5"
    demos.write_bytes(demos.read_bytes()[:1000])
    shutil.rmtree(directory / SMOKE_RESULTS / "cpd" / "Naive")  # a job must read them
    failed = build(directory)
    assert failed.returncode != 0
    logs = "".join(p.read_text() for p in (directory / "logs" / "smoke" / "distill").rglob("*.log"))
    assert f"{SMOKE_RESULTS}/demos/cube.h5: corrupt demonstrations" in logs
    assert "rule sample_demos" in logs
    result = build(directory)
    assert result.returncode == 0, result.stdout[-4000:]
    assert_same_table(directory, smoke_tree)


def test_a_corrupt_expert_is_named_then_rebuilt(smoke_tree: Path, tmp_path: Path):
    directory = clone(smoke_tree, tmp_path)
    selected = directory / SMOKE_RESULTS / "experts" / "rect" / "selected_model.zip"
    selected.write_bytes(b"\0" * 100)
    (directory / SMOKE_RESULTS / "demos" / "rect.h5").unlink()  # sample_demos reads it
    failed = build(directory)
    assert failed.returncode != 0
    # Both readers of the model may run at once (-j2): the first names the fault and sets
    # the file aside, the other names where it went.
    logs = directory / "logs" / "smoke"
    text = "".join(
        (logs / rule / "rect.log").read_text()
        for rule in ("sample_demos", "evaluate_expert")
        if (logs / rule / "rect.log").exists()
    )
    found = ("sha256 differs from the one select_expert recorded", "not a readable model")
    assert any(f"selected_model.zip: {problem}" in text for problem in found), text
    assert "Moved to results-smoke/experts/rect/selected_model.zip.corrupt" in text
    assert "FileNotFoundError" not in text
    result = build(directory)
    assert result.returncode == 0, result.stdout[-4000:]
    assert_same_table(directory, smoke_tree)


def test_a_float_for_an_integer_deletes_nothing(smoke_tree: Path, tmp_path: Path):
    directory = clone(smoke_tree, tmp_path)
    config = yaml.safe_load((directory / SMOKE).read_text())
    config["eval"]["episodes"] = 1.0
    (directory / "float.yaml").write_text(yaml.safe_dump(config))
    scores = directory / SMOKE_RESULTS / "experts" / "cube" / "scores.csv"
    before = scores.read_bytes()
    result = snakemake(directory, "-j2", TABLE, "--configfile", "float.yaml")
    assert result.returncode != 0 and "eval.episodes: 1.0 is not of type 'integer'" in result.stdout
    assert scores.read_bytes() == before
