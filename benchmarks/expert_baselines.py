"""Do the experts really rotate their objects? Experts against two baselines.

For every object of a config's stream: the mean score (degrees) of a uniform
random policy, of the constant grip-and-turn action, and of the selected expert
of a finished run (``results/experts/{object}/selected_model.zip``), all on the
config's physics and evaluation protocol, plus each expert seed's training wall
time from the job benchmarks.

    python benchmarks/expert_baselines.py [--config config.yaml] [--root .] [--episodes 5]
"""

from __future__ import annotations

import argparse
import csv
import json
from pathlib import Path

import numpy as np

from cpd.config import Config, load_config
from cpd.experts.select import load_expert
from cpd.sim.evaluate import evaluate_policy
from cpd.sim.scripted import GRIP_AND_TURN


class RandomPolicy:
    """Uniform actions in [-1, 1]^8 from a seeded generator."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return self.rng.uniform(-1, 1, 8).astype(np.float32), None


class ConstantPolicy:
    """The scripted grip-and-turn action, whatever the observation."""

    def predict(self, observation, state=None, episode_start=None, deterministic=False):
        return GRIP_AND_TURN, None


def training_wall_s(root: Path, name: str, seed: int) -> float | None:
    path = root / "logs" / "benchmarks" / "train_expert" / name / f"seed{seed}.tsv"
    if not path.is_file():
        return None
    with open(path, newline="") as handle:
        return float(next(csv.DictReader(handle, delimiter="\t"))["s"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--root", default=".", type=Path, help="directory holding results/")
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()
    config = Config.from_dict(load_config(args.config))
    physics, seed = config.physics, config.eval.seed

    print("| object | random | constant grip | expert | expert seed | train wall s per seed |")
    print("|---|---|---|---|---|---|")
    for name in config.objects:
        random_score = evaluate_policy(RandomPolicy(seed), name, physics, args.episodes, seed)
        constant = evaluate_policy(ConstantPolicy(), name, physics, args.episodes, seed)
        model = args.root / "results" / "experts" / name / "selected_model.zip"
        expert, chosen = "n/a", "n/a"
        if model.is_file():
            stats = evaluate_policy(load_expert(model), name, physics, args.episodes, seed)
            expert = f"{stats.mean_score:.1f}"
            chosen = str(json.loads(model.with_name("selected.json").read_text())["seed"])
        walls = [training_wall_s(args.root, name, s) for s in config.expert_seeds]
        wall_text = ", ".join("n/a" if w is None else f"{w:.0f}" for w in walls)
        print(
            f"| {name} | {random_score.mean_score:.1f} | {constant.mean_score:.1f} | {expert} "
            f"| {chosen} | {wall_text} |"
        )


if __name__ == "__main__":
    main()
