"""The cluster profile on a real Slurm: the smoke chain through workflow/profiles/slurm (slow).

Needs a running cluster whose default partition takes the jobs, e.g. the
single-node one of ``workflow/profiles/slurm/local-cluster.sh start`` (.ci/run
starts it when it can); skipped, with the reason, when there is none.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
from conftest import SMOKE, SMOKE_RESULTS, copy_workflow, snakemake

TABLE = f"{SMOKE_RESULTS}/tables/cpd_M100.csv"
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
def test_smoke_table_on_slurm_equals_the_local_run(smoke_tree: Path, tmp_path: Path) -> None:
    problem = cluster_problem()
    if problem:
        pytest.skip(f"Slurm cluster not available: {problem}")
    cluster = copy_workflow(tmp_path)
    result = snakemake(cluster, *PROFILES, TABLE, "--configfile", SMOKE, timeout=900)
    assert result.returncode == 0, result.stdout[-5000:]
    assert "has been submitted with SLURM jobid" in result.stdout  # ran through Slurm, not locally
    assert (cluster / TABLE).read_bytes() == (smoke_tree / TABLE).read_bytes()
