"""The shared first experience at a real scale: its cost, what a sharing run saves, and
whether the run it gives has the bytes of the run that trained its first experience itself.

Runs ``run_first_experience`` for (loss, run) on the demonstrations of a finished tree,
then ``run_stream`` of one strategy from it, and compares every result file with the
same run of that tree (made without sharing, or by an earlier commit); prints the wall
time of each (compare the tree's own benchmark file of that run). One thread.

    .venv/bin/python benchmarks/first_experience.py --tree results --strategy Naive --run 0
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from dataclasses import asdict
from pathlib import Path

import torch

from cpd.config import Config, load_config
from cpd.distill.run import distill_config_for, run_first_experience, run_stream
from cpd.distill.settings import REPLAY_STRATEGIES, relevant_distill_settings

COMPARED = ("scores.csv", "episodes.csv", "train_log.csv", "student.zip")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, required=True, help="a finished results tree")
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--strategy", default="Naive")
    parser.add_argument("--memory-size", type=int, default=100)
    parser.add_argument("--loss", default="kl")
    parser.add_argument("--run", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = Config.from_dict(load_config(args.config))
    demos = [args.tree / "demos" / f"{name}.h5" for name in config.objects]
    memory = args.memory_size if args.strategy in REPLAY_STRATEGIES else None
    where = [args.strategy, *([] if memory is None else [f"M{memory}"]), args.loss]
    reference = args.tree.joinpath("cpd", *where, f"run{args.run}")
    section = asdict(config.distill)
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch)
        start = time.monotonic()
        first = run_first_experience(
            demos,
            args.loss,
            args.run,
            distill_config_for("Naive", args.loss, relevant_distill_settings("Naive", section)),
            config.eval,
            config.physics,
            out / "first",
            code="benchmark",
        )
        first_s = time.monotonic() - start
        start = time.monotonic()
        run_stream(
            demos,
            args.strategy,
            memory,
            args.loss,
            args.run,
            distill_config_for(
                args.strategy, args.loss, relevant_distill_settings(args.strategy, section)
            ),
            config.eval,
            config.physics,
            out / "run",
            code="benchmark",
            first=first,
        )
        run_s = time.monotonic() - start
        names = [*COMPARED, *sorted(p.name for p in reference.glob("student_after_*.zip"))]
        same = {n: (out / "run" / n).read_bytes() == (reference / n).read_bytes() for n in names}
    print(
        json.dumps(
            {
                "reference": str(reference),
                "first_experience_s": round(first_s, 1),
                "sharing_run_s": round(run_s, 1),
                "identical": same,
            },
            indent=1,
        )
    )


if __name__ == "__main__":
    main()
