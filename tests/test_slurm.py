"""The cluster profile on a real Slurm: one object's chain through workflow/profiles/slurm (slow).

Needs a running cluster whose default partition takes the jobs, e.g. the
single-node one of ``workflow/profiles/slurm/local-cluster.sh start`` (.ci/run
starts it when it can); skipped, with the reason, when there is none.

The target is one object's demonstrations (2 expert jobs, the expert_post
group, the demonstrations: train, group and downstream jobs, not the whole
smoke DAG), with every expert in slices: ``CPD_SLICE_SECONDS`` makes each
expert job stop after its first PPO update, so Snakemake's retries submit a
second Slurm job that resumes from the checkpoint. The same target built with
``-j2``, unsliced, must give the same learning curves and demonstrations.
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import SMOKE, SMOKE_RESULTS, copy_workflow, snakemake

from cpd.attempts import SLICE_ENV
from cpd.demos.format import load_demos

OBJECT = "cube"
TARGET = f"{SMOKE_RESULTS}/demos/{OBJECT}.h5"
CURVES = [f"{SMOKE_RESULTS}/experts/{OBJECT}/seed{seed}/evaluations.csv" for seed in (0, 1)]
START = "workflow/profiles/slurm/local-cluster.sh start"
PROFILES = ("--profile", "workflow/profiles/slurm", "--profile", "workflow/profiles/slurm-local")
USABLE = {"idle", "mixed", "allocated", "completing"}


def cluster_problem() -> str | None:
    """Why no Slurm job could run here, or None when a node of the default partition is up."""
    if shutil.which("sinfo") is None or shutil.which("sbatch") is None:
        return f"no Slurm client (sinfo, sbatch); to start one: {START}"
    try:
        answer = subprocess.run(
            ["sinfo", "-h", "-o", "%P %T"], capture_output=True, text=True, timeout=30, check=False
        )
    except subprocess.TimeoutExpired:
        return "sinfo did not answer within 30 s"
    if answer.returncode != 0:
        return f"sinfo failed, the cluster is not up ({START}): {answer.stderr.strip()}"
    states = [line.split() for line in answer.stdout.splitlines() if line.strip()]
    default = [state for partition, state in states if partition.endswith("*")]
    if not any(state.rstrip("*~#$@") in USABLE for state in default):
        listing = answer.stdout.strip() or "nothing"
        return f"no usable node in the default partition (sinfo: {listing})"
    return None


@pytest.mark.slow
def test_sliced_experts_on_slurm_equal_the_local_run(tmp_path: Path) -> None:
    problem = cluster_problem()
    if problem:
        pytest.skip(f"Slurm cluster not available: {problem}")
    (tmp_path / "local").mkdir()
    (tmp_path / "cluster").mkdir()
    local = copy_workflow(tmp_path / "local")
    result = snakemake(local, "-j2", TARGET, "--configfile", SMOKE, timeout=600)
    assert result.returncode == 0, result.stdout[-5000:]

    cluster = copy_workflow(tmp_path / "cluster")
    result = snakemake(
        cluster, *PROFILES, TARGET, "--configfile", SMOKE, timeout=900, env={SLICE_ENV: "1"}
    )
    assert result.returncode == 0, result.stdout[-5000:]
    assert "has been submitted with SLURM jobid" in result.stdout  # ran through Slurm, not locally
    # Each expert: a first slice that stopped after its checkpoint, a second that resumed.
    assert _sliced_logs(cluster) == 2
    for curve in CURVES:
        assert (cluster / curve).read_bytes() == (local / curve).read_bytes(), curve
    ours, theirs = load_demos(cluster / TARGET), load_demos(local / TARGET)
    for field in dataclasses.fields(ours):
        a, b = getattr(ours, field.name), getattr(theirs, field.name)
        assert np.array_equal(a, b) if isinstance(a, np.ndarray) else a == b, field.name


def _sliced_logs(directory: Path) -> int:
    """Experts whose log history shows a slice that ended and one that resumed from it."""
    histories = (directory / "logs" / "smoke" / "train_expert" / OBJECT).glob("*.log.history")
    return sum(
        "slice ended at step 100" in text and "from step 100 to 200" in text
        for text in (path.read_text() for path in histories)
    )
