"""Which gait shape regrasps best? The workflow's own search over periods and harmonics.

Runs ``cpd.experts.gait.search_gait`` (rule ``search_gait``'s code) with the
config's physics and gait settings, changing only ``period`` and ``harmonics``
(and, for a budget curve, ``generations``, ``starts`` and ``popsize``),
for each object and seed given. One row per search is appended to ``--out``:
the chosen check's paper and upright scores on the search's 10 check starts, the
generation it came from, the episodes spent and the CPU minutes. The gaits go
beside it (``{out stem}/{object}-T{period}-H{harmonics}-s{seed}.json``).

    python benchmarks/gait_periods.py --objects cube cross --periods 10 20 40 \\
        --harmonics 1 --out benchmarks/teachers/gait_periods.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import logging
import time
from pathlib import Path

from cpd.config import Config, load_config
from cpd.experts.gait import GaitFiles, search_gait
from cpd.store.provenance import make_provenance

FIELDS = [
    "object",
    "period",
    "harmonics",
    "seed",
    "generations",
    "popsize",
    "starts",
    "chosen_generation",
    "episodes",
    "check_score",
    "check_upright_score",
    "cpu_min",
]


def search(config: Config, name: str, period: int, harmonics: int, seed: int, out: Path) -> dict:
    """One search; its per-generation curve and checks go to the gait's CSV beside ``out``."""
    gait_config = dataclasses.replace(config.gait, period=period, harmonics=harmonics)
    stem = out.with_suffix("") / f"{name}-T{period}-H{harmonics}-s{seed}"
    stem.parent.mkdir(parents=True, exist_ok=True)
    files = GaitFiles(gait=stem.with_suffix(".json"), generations=stem.with_suffix(".csv"))
    settings = {"object": name, "gait": dataclasses.asdict(gait_config)}
    provenance = make_provenance("gait_periods", settings, "benchmark", seed)
    cpu = time.process_time()
    search_gait(name, seed, gait_config, config.physics, files, provenance)
    record = json.loads(files.gait.read_text())
    return {
        "object": name,
        "period": period,
        "harmonics": harmonics,
        "seed": seed,
        "generations": gait_config.generations,
        "popsize": gait_config.popsize,
        "starts": gait_config.starts,
        "chosen_generation": record["chosen_generation"],
        "episodes": record["episodes"],
        "check_score": round(record["check_score"], 1),
        "check_upright_score": round(record["check_upright_score"], 1),
        "cpu_min": round((time.process_time() - cpu) / 60, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--objects", nargs="+", default=["cube"])
    parser.add_argument("--periods", nargs="+", type=int, default=[20])
    parser.add_argument("--harmonics", nargs="+", type=int, default=[1])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0])
    parser.add_argument("--generations", type=int, help="default: the config's")
    parser.add_argument("--starts", type=int, help="perturbed starts per candidate")
    parser.add_argument("--popsize", type=int, help="default: the config's")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()
    # The search's per-generation lines (rate, ETA, checks) are its progress.
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    config = Config.from_dict(load_config(args.config))
    budget = {k: getattr(args, k) for k in ("generations", "starts", "popsize")}
    gait = dataclasses.replace(config.gait, **{k: v for k, v in budget.items() if v is not None})
    config = dataclasses.replace(config, gait=gait)
    for name in args.objects:
        for period in args.periods:
            for harmonics in args.harmonics:
                for seed in args.seeds:
                    row = search(config, name, period, harmonics, seed, args.out)
                    new = not args.out.is_file()
                    with open(args.out, "a", newline="") as handle:
                        writer = csv.DictWriter(handle, fieldnames=FIELDS)
                        if new:
                            writer.writeheader()
                        writer.writerow(row)
                    print(", ".join(f"{k} {v}" for k, v in row.items()), flush=True)


if __name__ == "__main__":
    main()
