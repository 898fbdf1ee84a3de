"""Method classes at equal budgets: the training curves of workflow expert jobs, with their cost.

Issue 20's grid (``workflow/configs/grid_ppo.yaml``, ``grid_residual.yaml``)
runs the workflow's own ``train_expert`` job per method, object and seed, with an
evaluation every 10k steps on 5 episodes at the config's physics (the reference
physics). This script joins each job's ``evaluations.csv`` (steps, mean return,
mean score) with the wall clock of its log's ``eval at N steps`` lines (time
since the attempt began, summed over earlier attempts of a resumed job) and
the job's benchmark record (``cpu_time`` / ``s``), so each point gets the
core-minutes spent to reach it: wall minutes x the job's CPU share (one
torch thread, so at most one core). Snakemake's record covers the last attempt
only, so for a job resumed across attempts that ran beside more jobs than
cores the earlier attempts' share is overstated: its core-minutes are an upper
bound. A gait recipe's search is a job of its own;
its CPU minutes come from its benchmark record, or, where the search was
restored from the content-addressed cache, from whichever tree named by
``--search-logs`` computed it. A job still running or stopped has no
``evaluations.csv`` or benchmark record yet: its points come from its log
(``finished`` false, no score spread, core-minutes = wall minutes, an upper
bound). One row per evaluation goes to ``--out``;
``--budgets`` prints a markdown table of the score at those steps, the best
evaluation's (the job's expert), and a least-squares line of score against
log10(steps) from ``--fit-from`` steps on (100k: past the first rise): its
slope in degrees per 10x steps and the steps where it reaches the goal, the
paper's single-expert student (``cpd.results.paper.paper_expert_level``).
One seed's line is an order of magnitude, not a budget to plan on.

    python benchmarks/grid_curves.py ppo=results-grid_ppo:logs/grid_ppo \\
        gait_residual=results-grid_residual:logs/grid_residual \\
        --search-logs logs logs/seed1 --out benchmarks/teachers/grid.csv \\
        --budgets 0 50000 100000 200000
"""

from __future__ import annotations

import argparse
import csv
import re
from dataclasses import asdict, dataclass, fields
from datetime import datetime
from pathlib import Path

import numpy as np

from cpd.results.paper import load_paper, paper_expert_level

ATTEMPT = re.compile(r"^==== attempt started (\S+) ")
EVAL = re.compile(
    r"^(\S+ \S+) INFO cpd\.experts\.train: eval at (\d+) steps: return (\S+), score (\S+) deg"
)
FRESH = " from step 0 to "
"""An attempt that started training afresh (no checkpoint it could resume)."""
RESTORED = "restored"
STAMP = "%Y-%m-%d %H:%M:%S,%f"


@dataclass(frozen=True)
class Point:
    """One evaluation of one expert job, with what it cost to get there."""

    method: str
    object: str
    seed: int
    finished: bool  # False: a job still running or stopped, its points from its log
    steps: int
    score: float
    score_std: float
    mean_return: float
    wall_min: float
    cpu_min: float
    search_cpu_min: float


def logged_evaluations(log_history: Path) -> dict[int, tuple[float, float, float]]:
    """(seconds into the job, mean return, mean score) of each ``eval at N steps`` line, by N.

    An attempt that trains from step 0 discards what earlier attempts spent
    (their checkpoints were for other settings or code).
    """
    evaluations: dict[int, tuple[float, float, float]] = {}
    spent = 0.0  # the earlier attempts' wall time
    start = last = None
    for line in log_history.read_text().splitlines():
        if match := ATTEMPT.match(line):
            if start is not None and last is not None:
                spent += (last - start).total_seconds()
            start = last = datetime.fromisoformat(match.group(1)).replace(tzinfo=None)
            continue
        stamp = line[:23]
        try:
            last = datetime.strptime(stamp, STAMP)
        except ValueError:
            continue
        if FRESH in line:
            spent, start, evaluations = 0.0, last, {}
        elif start is not None and (match := EVAL.match(line)):
            seconds = spent + (last - start).total_seconds()
            evaluations[int(match.group(2))] = (
                seconds,
                float(match.group(3)),
                float(match.group(4)),
            )
    return evaluations


def benchmark(path: Path) -> tuple[float, float] | None:
    """(wall seconds, CPU seconds) of a job's Snakemake benchmark record."""
    if not path.is_file():
        return None
    with path.open() as handle:
        row = next(csv.DictReader(handle, delimiter="\t"))
    return float(row["s"]), float(row["cpu_time"])


def search_cpu_minutes(logs: Path, search_logs: list[Path], job: str) -> float:
    """CPU minutes of a job's gait search; 0 for a method without one (no search log in its
    own tree). A search restored from the cache is priced from the tree that computed it."""
    own = logs / "search_gait" / f"{job}.log"
    if not own.is_file():
        return 0.0
    sources = [logs] if RESTORED not in own.read_text() else search_logs
    for source in sources:
        log = source / "search_gait" / f"{job}.log"
        if not log.is_file() or RESTORED in log.read_text():
            continue
        record = benchmark(source / "benchmarks" / "search_gait" / f"{job}.tsv")
        if record is None:
            raise SystemExit(f"no benchmark record for the gait search {job} under {source}")
        return record[1] / 60
    raise SystemExit(f"the gait search {job} was restored; name its tree with --search-logs")


def points(method: str, results: Path, logs: Path, search_logs: list[Path]) -> list[Point]:
    """Every evaluation of every expert job of one method's trees, finished or not."""
    rows: list[Point] = []
    for history in sorted(logs.glob("train_expert/*/seed*.log.history")):
        name, seed = history.parent.name, int(history.name.split(".")[0][4:])
        job = f"{name}/seed{seed}"
        logged = logged_evaluations(history)
        evaluations = results / "experts" / job / "evaluations.csv"
        finished = evaluations.is_file()
        record = benchmark(logs / "benchmarks" / "train_expert" / f"{job}.tsv")
        share = record[1] / record[0] if record and finished else 1.0
        search = search_cpu_minutes(logs, search_logs, job)
        if finished:
            with evaluations.open() as handle:
                table = [
                    (int(r["steps"]), float(r["return"]), float(r["score"]), float(r["score_std"]))
                    for r in csv.DictReader(handle)
                ]
        else:
            table = [(n, ret, score, float("nan")) for n, (_, ret, score) in logged.items()]
        for steps, mean_return, score, score_std in table:
            if steps not in logged and steps > 0:
                raise SystemExit(f"{job}: no 'eval at {steps} steps' line in its log")
            wall = logged[steps][0] / 60 if steps in logged else 0.0  # step 0: the gait's
            rows.append(
                Point(
                    method,
                    name,
                    seed,
                    finished,
                    steps,
                    score,
                    score_std,
                    mean_return,
                    round(wall, 2),
                    round(wall * share, 2),
                    round(search, 2),
                )
            )
    return rows


def goal_line(curve: list[Point], goal: float, fit_from: int) -> tuple[float, float | None] | None:
    """Slope (degrees per 10x steps) of score on log10(steps) from ``fit_from``; steps at goal.

    None where fewer than two points are that far along.
    """
    at = [r for r in curve if r.steps >= fit_from]
    if len(at) < 2:
        return None
    slope, intercept = np.polyfit(np.log10([r.steps for r in at]), [r.score for r in at], 1)
    if slope <= 0:
        return float(slope), None
    return float(slope), float(10 ** ((goal - intercept) / slope))


def table(rows: list[Point], budgets: list[int], fit_from: int) -> str:
    """Markdown: per method, object and seed, the score at each budget (CPU minutes in all)."""
    goals = paper_expert_level(load_paper())
    header = ["method", "object", "seed", *(f"{b // 1000}k" for b in budgets)]
    header += ["expert (best evaluation)", "degrees per 10x steps", "steps at the goal"]
    lines = ["| " + " | ".join(header) + " |", "|---|---|---:|" + "---:|" * (len(budgets) + 3)]
    keys = dict.fromkeys((r.method, r.object, r.seed) for r in rows)
    for key in keys:
        curve = [r for r in rows if (r.method, r.object, r.seed) == key]
        cells = [key[0], key[1], str(key[2]) + ("" if curve[0].finished else " (unfinished)")]
        for budget in budgets:
            at = [r for r in curve if r.steps == budget]
            cells.append(
                f"{at[0].score:.1f} ({at[0].cpu_min + at[0].search_cpu_min:.0f})" if at else "-"
            )
        best = max(curve, key=lambda r: r.mean_return)
        cells.append(f"{best.score:.1f} at {best.steps // 1000}k")
        line = goal_line(curve, goals[key[1]], fit_from)
        if line is None:
            cells += ["-", "-"]
        else:
            slope, steps = line
            cells += [f"{slope:.0f}", f"{steps:.1e}" if steps is not None else "never"]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _point(row: dict[str, str]) -> Point:
    """A ``Point`` from a row of an ``--out`` file."""
    kinds = {f.name: f.type for f in fields(Point)}
    convert = {"str": str, "int": int, "float": float, "bool": lambda v: v == "True"}
    return Point(**{k: convert[kinds[k]](v) for k, v in row.items()})


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs="*", help="METHOD=RESULTS_DIR:LOGS_DIR")
    parser.add_argument(
        "--rows", type=Path, help="print the table from an earlier --out file instead of trees"
    )
    parser.add_argument(
        "--search-logs",
        type=Path,
        nargs="*",
        default=[],
        help="logs of the trees that computed the cached searches",
    )
    parser.add_argument("--out", type=Path)
    parser.add_argument("--budgets", type=int, nargs="*", default=[])
    parser.add_argument("--fit-from", type=int, default=100_000)
    args = parser.parse_args()
    if args.rows is not None:
        with args.rows.open(newline="") as handle:
            print(table([_point(r) for r in csv.DictReader(handle)], args.budgets, args.fit_from))
        return
    if not args.trees or args.out is None:
        parser.error("give METHOD=RESULTS_DIR:LOGS_DIR trees and --out, or --rows")
    rows: list[Point] = []
    for tree in args.trees:
        method, _, dirs = tree.partition("=")
        results, _, logs = dirs.partition(":")
        if not (method and results and logs):
            parser.error(f"expected METHOD=RESULTS_DIR:LOGS_DIR, got {tree!r}")
        rows += points(method, Path(results), Path(logs), args.search_logs)
    with args.out.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=[f.name for f in fields(Point)])
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)
    if args.budgets:
        print(table(rows, args.budgets, args.fit_from))


if __name__ == "__main__":
    main()
