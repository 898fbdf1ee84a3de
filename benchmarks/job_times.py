"""What a finished workflow cost, per rule: from Snakemake's per-job benchmark files.

Every rule writes ``{logs_dir}/benchmarks/{rule}/...tsv`` (wall seconds ``s``
and ``cpu_time`` of its job). Summed per rule they give the core-time of the
whole target; divided by the cores of ``-j`` they bound its wall time from
below (jobs wait for their inputs, so the real wall time is longer).

    python benchmarks/job_times.py [logs/benchmarks] [--cores 2]
"""

from __future__ import annotations

import argparse
import csv
from collections import defaultdict
from pathlib import Path


def job_times(root: Path) -> dict[str, list[float]]:
    """Wall seconds of every job, by rule (the first directory under ``root``)."""
    times: dict[str, list[float]] = defaultdict(list)
    for path in sorted(root.rglob("*.tsv")):
        with open(path, newline="") as handle:
            rows = list(csv.DictReader(handle, delimiter="\t"))
        if rows:  # a job's file has its header and one row
            times[path.relative_to(root).parts[0]].append(float(rows[-1]["s"]))
    return dict(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("root", nargs="?", type=Path, default=Path("logs/benchmarks"))
    parser.add_argument("--cores", type=int, default=2)
    args = parser.parse_args()
    times = job_times(args.root)
    if not times:
        raise SystemExit(f"{args.root}: no benchmark files (has the workflow run?)")
    print("| rule | jobs | total min | mean min | max min |")
    print("|---|---:|---:|---:|---:|")
    for rule, seconds in sorted(times.items(), key=lambda item: -sum(item[1])):
        print(
            f"| {rule} | {len(seconds)} | {sum(seconds) / 60:.1f} | "
            f"{sum(seconds) / len(seconds) / 60:.1f} | {max(seconds) / 60:.1f} |"
        )
    total = sum(sum(seconds) for seconds in times.values())
    jobs = sum(len(seconds) for seconds in times.values())
    print(
        f"\n{jobs} jobs, {total / 3600:.2f} core-hours; at least "
        f"{total / 3600 / args.cores:.2f} h wall with -j{args.cores}"
    )


if __name__ == "__main__":
    main()
