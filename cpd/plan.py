"""What a Snakemake command will cost before it starts: jobs, core-hours and wall time per rule.

``snakemake -n`` lists the jobs (176 of them for the default target) but no
time. Each job's cost is estimated, best source first: the job's own benchmark
file from an earlier run here (the same job, on this machine), the mean of its
rule's benchmark files here, then the figures measured for the shipped scales
(``cpd/data/job_minutes.csv``, with where each was measured). A rule with no
measurement says so instead of guessing. Wall time with ``-j N`` is bounded
below by core time / N (jobs wait for their inputs) and by the longest job.
Jobs the output cache restores cost seconds; the plan counts them as computed.
"""

from __future__ import annotations

import csv
import re
import subprocess
import sys
from collections import defaultdict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path

SHIPPED = Path(__file__).resolve().parent / "data" / "job_minutes.csv"
_JOB = re.compile(r"^(local)?rule (\w+):")
_BENCHMARK = re.compile(r"^\s+benchmark: (\S+)")
_RESOURCES = re.compile(r"^\s+resources: (.*)$")
STALE = "made from inputs that are gone; a real run would move it"
"""How the Snakefile's dry run names an output a real run would set aside."""


@dataclass(frozen=True)
class PlannedJob:
    """One job of a dry run: its rule, benchmark file, whether it runs in the main
    Snakemake (a local rule), and its resources as Snakemake printed them."""

    rule: str
    benchmark: str | None
    local: bool = False
    resources: tuple[tuple[str, str], ...] = ()

    def resource(self, name: str) -> str | None:
        return dict(self.resources).get(name)


@dataclass(frozen=True)
class RuleCost:
    """A rule's jobs and their estimated minutes; ``source`` says where the minutes come from."""

    rule: str
    jobs: int
    minutes: float | None  # all its jobs together, core-minutes; None: never measured
    longest: float | None
    source: str


def planned_jobs(dry_run_output: str) -> list[PlannedJob]:
    """The jobs of a ``snakemake -n`` output, each with its benchmark file (if the rule has one)."""
    jobs: list[PlannedJob] = []
    for line in dry_run_output.splitlines():
        if match := _JOB.match(line):
            jobs.append(PlannedJob(match.group(2), None, local=bool(match.group(1))))
        elif (match := _BENCHMARK.match(line)) and jobs and jobs[-1].benchmark is None:
            jobs[-1] = replace(jobs[-1], benchmark=match.group(1))
        elif (match := _RESOURCES.match(line)) and jobs and not jobs[-1].resources:
            pairs = (item.split("=", 1) for item in match.group(1).split(", ") if "=" in item)
            jobs[-1] = replace(jobs[-1], resources=tuple((k, v) for k, v in pairs))
    return jobs


def benchmark_minutes(path: Path) -> float | None:
    """Wall minutes of a Snakemake benchmark file's last row (its ``s`` column)."""
    try:
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle, delimiter="\t"))
    except OSError:
        return None
    return float(rows[-1]["s"]) / 60 if rows and rows[-1].get("s") else None


BASED_ON = {"workstation": "default"}
"""Scales that are another one with longer experts (workflow/configs/workstation.yaml): a rule
without a figure of its own costs what it costs there."""


def shipped_minutes(scale: str, path: Path = SHIPPED) -> dict[str, tuple[float, str]]:
    """Per rule, (minutes per job, where it was measured) for ``scale`` from the shipped table,
    with the figures of the scale it is based on (``BASED_ON``) where it has none."""
    with open(path, newline="") as handle:
        rows = [r for r in csv.DictReader(line for line in handle if not line.startswith("#"))]
    base = BASED_ON.get(scale)
    figures = {
        r["rule"]: (float(r["minutes_per_job"]), f"as at {base} scale: {r['source']}")
        for r in rows
        if base is not None and r["scale"] == base
    }
    figures.update(
        (r["rule"], (float(r["minutes_per_job"]), r["source"])) for r in rows if r["scale"] == scale
    )
    return figures


def estimate(
    jobs: Sequence[PlannedJob], root: Path, shipped: Mapping[str, tuple[float, str]]
) -> list[RuleCost]:
    """Cost per rule, in the order rules first appear in the plan."""
    by_rule: dict[str, list[PlannedJob]] = defaultdict(list)
    for job in jobs:
        by_rule[job.rule].append(job)
    costs = []
    for rule, rule_jobs in by_rule.items():
        own = [benchmark_minutes(root / j.benchmark) if j.benchmark else None for j in rule_jobs]
        siblings = {
            p
            for j in rule_jobs
            if j.benchmark
            for p in (root / j.benchmark).parents[0].rglob("*.tsv")
        }
        here = [m for m in (benchmark_minutes(p) for p in siblings) if m is not None]
        if not any(j.benchmark for j in rule_jobs):
            costs.append(RuleCost(rule, len(rule_jobs), 0.0, 0.0, "no benchmark: a target rule"))
            continue
        if here:
            fallback, source = sum(here) / len(here), f"measured here ({len(here)} earlier jobs)"
        elif rule in shipped:
            fallback, source = shipped[rule][0], f"shipped: {shipped[rule][1]}"
        else:
            fallback, source = None, "no measurement"
        minutes = [m if m is not None else fallback for m in own]
        known = [m for m in minutes if m is not None]
        if any(m is not None for m in own):
            source = f"{sum(m is not None for m in own)} of these jobs measured here; " + source
        costs.append(
            RuleCost(
                rule=rule,
                jobs=len(rule_jobs),
                minutes=sum(known) if len(known) == len(minutes) else None,
                longest=max(known) if known else None,
                source=source,
            )
        )
    return costs


def _cores(arguments: Sequence[str]) -> int:
    for k, arg in enumerate(arguments):
        for flag in ("-j", "--jobs", "-c", "--cores"):
            value = None
            if arg == flag and k + 1 < len(arguments):
                value = arguments[k + 1]
            elif arg.startswith(flag) and flag.startswith("-") and not flag.startswith("--"):
                value = arg[len(flag) :] or None
            elif arg.startswith(flag + "="):
                value = arg.split("=", 1)[1]
            if value and value.isdigit():
                return int(value)
    return 1


def render(costs: Sequence[RuleCost], cores: int, command: str) -> str:
    lines = [f"plan for: {command}", ""]
    width = max([len("rule"), *(len(c.rule) for c in costs)])
    lines.append(f"{'rule':<{width}}  {'jobs':>5}  {'core-min':>9}  source")
    for c in costs:
        minutes = "?" if c.minutes is None else f"{c.minutes:.1f}"
        lines.append(f"{c.rule:<{width}}  {c.jobs:>5}  {minutes:>9}  {c.source}")
    jobs = sum(c.jobs for c in costs)
    known = [c for c in costs if c.minutes is not None]
    total = sum(c.minutes for c in known)
    longest = max((c.longest for c in costs if c.longest is not None), default=0.0)
    wall = max(total / cores, longest)
    unknown = [c.rule for c in costs if c.minutes is None]
    lines += [
        "",
        f"total: {jobs} jobs, {total / 60:.1f} core-hours"
        + (f" (without {', '.join(unknown)}: not measured)" if unknown else ""),
        f"wall time with {cores} core{'s' if cores > 1 else ''}: at least {wall / 60:.1f} h "
        "(core time / cores, or the longest job; jobs wait for their inputs)",
    ]
    if not jobs:
        lines = [f"plan for: {command}", "", "nothing to be done"]
    return "\n".join(lines)


def plan(
    arguments: Sequence[str],
    root: Path,
    scale: str,
    verdict: Callable[[Sequence[PlannedJob]], str | None] | None = None,
) -> str:
    """Dry-run ``snakemake ARGUMENTS`` in ``root`` and estimate what it will cost.

    ``verdict`` adds a line about the planned jobs (the cluster's time limits,
    :func:`cpd.cluster.check.dry_run_verdict`).
    """
    command = [sys.executable, "-m", "snakemake", "-n", *arguments]
    result = subprocess.run(command, cwd=root, capture_output=True, text=True, check=False)
    output = result.stdout + result.stderr
    if result.returncode != 0:
        raise ValueError(f"snakemake -n failed:\n{output[-3000:]}")
    jobs = planned_jobs(output)
    costs = estimate(jobs, root, shipped_minutes(scale))
    text = render(costs, _cores(arguments), "snakemake " + " ".join(arguments))
    said = verdict(jobs) if verdict is not None else None
    if said:
        text += f"\n{said}"
    stale = [line.split(": made from", 1)[0] for line in output.splitlines() if STALE in line]
    if stale:
        text += (
            f"\nnot priced: {len(stale)} stale output(s) a real run would set aside and "
            f"rebuild, with what they need: {', '.join(stale)}"
        )
    return text
