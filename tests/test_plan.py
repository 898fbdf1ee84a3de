"""``cpd plan``: jobs and their cost from a real dry run, measured figures first."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from cpd.plan import PlannedJob, estimate, planned_jobs, render, shipped_minutes

CPD = str(Path(sys.executable).with_name("cpd"))  # the console script beside python
DRY_RUN = """\
rule train_expert:
    output: results/experts/cube/seed0/meta.json
    log: logs/train_expert/cube/seed0.log
    benchmark: logs/benchmarks/train_expert/cube/seed0.tsv
    wildcards: object=cube, seed=0

rule train_expert:
    output: results/experts/rect/seed0/meta.json
    benchmark: logs/benchmarks/train_expert/rect/seed0.tsv

localrule all:
    input: results/tables/cpd_M100.csv
"""


def _benchmark(path: Path, seconds: float) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f"s\th:m:s\tcpu_time\n{seconds}\t0:00:00\t{seconds}\n")


def test_dry_run_jobs_carry_their_benchmark_files() -> None:
    assert planned_jobs(DRY_RUN) == [
        PlannedJob("train_expert", "logs/benchmarks/train_expert/cube/seed0.tsv"),
        PlannedJob("train_expert", "logs/benchmarks/train_expert/rect/seed0.tsv"),
        PlannedJob("all", None, local=True),
    ]


def test_a_jobs_own_benchmark_then_its_rules_then_the_shipped_figure(tmp_path: Path) -> None:
    jobs = planned_jobs(DRY_RUN)
    shipped = {"train_expert": (26.0, "docs")}
    (cost, target) = estimate(jobs, tmp_path, shipped)
    assert (cost.jobs, cost.minutes) == (2, 52.0) and cost.source == "shipped: docs"
    assert target.minutes == 0.0 and "target rule" in target.source

    _benchmark(tmp_path / "logs/benchmarks/train_expert/cube/seed0.tsv", 600.0)
    (cost, _) = estimate(jobs, tmp_path, shipped)
    assert cost.minutes == 20.0  # the cube measured here (10), the rect as its rule's mean
    assert cost.source.startswith("1 of these jobs measured here")

    (cost,) = estimate(jobs[:1], tmp_path / "elsewhere", {})
    assert cost.minutes is None and cost.source == "no measurement"
    text = render([cost], cores=2, command="snakemake -j2")
    assert "without train_expert: not measured" in text


def test_render_bounds_the_wall_time_by_cores_and_longest_job(tmp_path: Path) -> None:
    (cost, _) = estimate(planned_jobs(DRY_RUN), tmp_path, {"train_expert": (60.0, "x")})
    text = render([cost], cores=2, command="snakemake -j2")
    assert "total: 2 jobs, 2.0 core-hours" in text
    assert "wall time with 2 cores: at least 1.0 h" in text
    assert "at least 1.0 h" in render([cost], cores=8, command="snakemake -j8")  # longest job


def test_every_shipped_scale_prices_its_experts() -> None:
    for scale in ("smoke", "default", "paper", "workstation"):
        assert shipped_minutes(scale)["train_expert"][0] > 0


def test_the_workstation_scale_prices_the_rest_as_the_default_does() -> None:
    workstation, default = shipped_minutes("workstation"), shipped_minutes("default")
    assert workstation["train_expert"][0] > default["train_expert"][0]
    minutes, source = workstation["distill_replay"]
    assert minutes == default["distill_replay"][0] and source.startswith("as at default scale: ")
    assert set(workstation) == set(default)


def test_cpd_plan_dry_runs_the_smoke_target(workflow_copy: Path) -> None:
    command = [CPD, "plan", "-j2"]
    command += ["results-smoke/tables/cpd_M100.csv", "--configfile", "workflow/configs/smoke.yaml"]
    result = subprocess.run(command, cwd=workflow_copy, capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert "train_expert          4" in result.stdout  # 2 objects x 2 seeds in the smoke config
    assert "shipped: smoke run" in result.stdout and "core-hours" in result.stdout
