"""What a finished workflow cost, per rule: every attempt of every job.

Every rule writes ``{logs_dir}/benchmarks/{rule}/...tsv`` (wall seconds ``s``
and ``cpu_time`` of its job), but Snakemake writes it for the last, successful
attempt only: the earlier slices of an expert and the attempts that failed or
were preempted are not in it. ``cpd.store.provenance.log_to`` records each attempt
beside the job's log (``{logs_dir}/{rule}/....log.attempts.tsv``: start, end,
wall seconds, Slurm job id); where a job has that record, its time is the sum
of its attempts, otherwise its benchmark's ``s``. An attempt killed without a
chance to write its row (SIGKILL, out of memory) still has its header line in
``....log.history`` and is counted as unrecorded.

Summed per rule, the times give the core-time of the whole target; divided by
the cores of ``-j`` they bound its wall time from below (jobs wait for their
inputs, so the real wall time is longer). A logs directory that several runs
wrote keeps every run's attempts: ``--since`` (UTC, ISO 8601) counts only the
attempts (and benchmark files) of the run that started then.

    python benchmarks/job_times.py [logs/benchmarks] [--cores 2] [--since 2026-12-24T00:53:00]
"""

from __future__ import annotations

import argparse
import csv
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

HEADER = "==== attempt started "
"""How ``log_to`` starts each attempt in ``....log.history``."""


@dataclass
class Job:
    """One job's wall seconds over all its recorded attempts."""

    seconds: float
    attempts: int
    unrecorded: int = 0  # attempts with a header but no row (killed by SIGKILL)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle, delimiter="\t"))


def _other_scale(path: Path, logs: Path) -> bool:
    """Whether ``path`` is in another scale's logs directory nested in ``logs`` (logs/smoke)."""
    return any(
        (parent / "benchmarks").is_dir() for parent in path.parents if logs in parent.parents
    )


def _started(row: dict[str, str]) -> datetime:
    return datetime.fromisoformat(row["start"].replace("Z", "+00:00"))


def job_times(
    root: Path, logs: Path | None = None, since: datetime | None = None
) -> dict[str, dict[str, Job]]:
    """Every job by rule (the first directory) and name: from attempts, else benchmarks.

    ``root`` is the benchmarks directory; ``logs`` (default: its parent, where
    the workflow puts it) holds the jobs' logs with their attempt records. With
    ``since``, only attempts started then or later count, and benchmark files
    written then or later.
    """
    logs = root.parent if logs is None else logs
    jobs: dict[str, dict[str, Job]] = {}
    for path in sorted(root.rglob("*.tsv")):
        if since is not None and path.stat().st_mtime < since.timestamp():
            continue
        rows = _rows(path)
        if rows:  # a job's file has its header and one row
            rule, *name = path.relative_to(root).with_suffix("").parts
            jobs.setdefault(rule, {})["/".join(name)] = Job(float(rows[-1]["s"]), 1)
    for path in sorted(logs.rglob("*.log.attempts.tsv")):
        if root in path.parents or _other_scale(path, logs):
            continue
        rule, *name = path.relative_to(logs).parts
        key = "/".join(name).removesuffix(".log.attempts.tsv")
        rows = _rows(path)
        history = path.with_name(path.name.removesuffix(".attempts.tsv") + ".history")
        started = history.read_text().count(HEADER) if history.is_file() else len(rows)
        if since is not None:
            earlier = sum(_started(row) < since for row in rows)
            rows = [row for row in rows if _started(row) >= since]
            started -= earlier
            if not rows:
                jobs.get(rule, {}).pop(key, None)
                continue
        jobs.setdefault(rule, {})[key] = Job(
            sum(float(row["s"]) for row in rows), len(rows), max(0, started - len(rows))
        )
    return jobs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=Path("logs/benchmarks"))
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--since", type=datetime.fromisoformat, default=None, help="UTC")
    args = parser.parse_args()
    since = None if args.since is None else args.since.replace(tzinfo=args.since.tzinfo or UTC)
    times = job_times(args.root, since=since)
    if not times:
        raise SystemExit(f"{args.root}: no benchmark files (has the workflow run?)")
    print("| rule | jobs | attempts | total min | mean min | max min |")
    print("|---|---:|---:|---:|---:|---:|")
    by_total = sorted(times.items(), key=lambda item: -sum(j.seconds for j in item[1].values()))
    for rule, jobs in by_total:
        seconds = [job.seconds for job in jobs.values()]
        print(
            f"| {rule} | {len(seconds)} | {sum(j.attempts for j in jobs.values())} | "
            f"{sum(seconds) / 60:.1f} | {sum(seconds) / len(seconds) / 60:.1f} | "
            f"{max(seconds) / 60:.1f} |"
        )
    total = sum(job.seconds for jobs in times.values() for job in jobs.values())
    count = sum(len(jobs) for jobs in times.values())
    print(
        f"\n{count} jobs, {total / 3600:.2f} core-hours; at least "
        f"{total / 3600 / args.cores:.2f} h wall with -j{args.cores}"
    )
    unrecorded = sum(job.unrecorded for jobs in times.values() for job in jobs.values())
    if unrecorded:
        print(f"{unrecorded} attempts were killed before recording their time (not counted)")


if __name__ == "__main__":
    main()
