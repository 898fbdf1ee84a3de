"""How much of forgetting and backward transfer is evaluation noise? CRN versus not.

The students of finished continual runs (``student_after_{i}_{object}.zip``) are
held fixed and only their evaluation episodes change. For each of ``--draws``
evaluation seeds, the score matrix is measured twice:

- common random numbers (the workflow's scheme): every row on the same episodes;
- independent episodes per row (the scheme before it): row ``i`` on its own seeds.

Printed per run and scheme: the mean and the standard deviation over draws of
forgetting (Chaudhry: best earlier score minus final, averaged over objects) and
of backward transfer. With start-pose noise, independent rows inflate forgetting
(a max over noisy rows) and widen both spreads; CRN should not.

    python benchmarks/crn_spread.py results/cpd/ReplayBR/M100/kl/run0 [more run dirs] \\
        [--config config.yaml] [--draws 4] [--episodes 5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from cpd.config import Config, PhysicsConfig, load_config
from cpd.results.tables import backward_transfer, forgetting
from cpd.seeds import derive_seed
from cpd.sim.evaluate import evaluate_on_objects
from cpd.store.inputs import load_model


def _students(run_dir: Path, stream: list[str]) -> list[Path]:
    paths = [run_dir / f"student_after_{i}_{name}.zip" for i, name in enumerate(stream)]
    missing = [str(p) for p in paths if not p.is_file()]
    if missing:
        raise SystemExit(f"{run_dir}: no students {missing} (a replay or Naive run's directory?)")
    return paths


def _matrix(
    models: list, stream: list[str], physics: PhysicsConfig, episodes: int, seeds: list[int]
) -> np.ndarray:
    rows = []
    for model, seed in zip(models, seeds, strict=True):
        stats = evaluate_on_objects(model, stream, physics, episodes, seed)
        rows.append([stats[name].mean_score for name in stream])
    return np.asarray(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--draws", type=int, default=4)
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()
    config = Config.from_dict(load_config(args.config))
    stream = list(config.objects)
    print("| run | scheme | forgetting mean | forgetting std | BWT mean | BWT std |")
    print("|---|---|---:|---:|---:|---:|")
    for run_dir in args.runs:
        models = [load_model(p, "distill") for p in _students(run_dir, stream)]
        results: dict[str, list[tuple[float, float]]] = {"CRN": [], "independent": []}
        for draw in range(args.draws):
            base = derive_seed(config.eval.seed, 100, draw)
            schemes = {
                "CRN": [base] * len(stream),
                "independent": [derive_seed(base, i) for i in range(len(stream))],
            }
            for scheme, seeds in schemes.items():
                scores = _matrix(models, stream, config.physics, args.episodes, seeds)
                results[scheme].append(
                    (float(forgetting(scores).mean()), backward_transfer(scores))
                )
        for scheme, values in results.items():
            f, b = np.asarray(values).T
            print(
                f"| {run_dir} | {scheme} | {f.mean():.1f} | {f.std(ddof=1):.1f} "
                f"| {b.mean():.1f} | {b.std(ddof=1):.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
