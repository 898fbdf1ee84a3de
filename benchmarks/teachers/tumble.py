"""In-hand or tumble? ``benchmarks/tumble_check.py`` for the teachers' saved models.

For each model saved by ``expert_recipes.py --save-models`` (named
``{object}-{recipe}-seed{seed}-{steps}.zip``) this replays the evaluation
episodes of ``evaluate_expert`` at the reference physics (settling reset) in
the recipe's env (its gait clock included) and prints each episode's score
and the tilt of the object's own z axis from its start: at the end and the
largest on the way.

    python benchmarks/teachers/tumble.py benchmarks/results/teachers-models/cube-tqc-seed0-50000.zip
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from sb3_contrib import TQC
from stable_baselines3 import PPO, SAC

from cpd.config import Config, load_config
from cpd.seeds import expert_evaluation_seed
from cpd.sim.evaluate import episode_seeds

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from expert_recipes import RECIPES, recipe_env
from tumble_check import episode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("models", nargs="+", type=Path)
    parser.add_argument("--config", default="config.yaml")
    args = parser.parse_args()
    config = Config.from_dict(load_config(args.config))
    reference = config.physics.reference()
    seeds = episode_seeds(expert_evaluation_seed(config.eval.seed), config.eval.episodes)
    print("| model | episode | score | end tilt | max tilt |")
    print("|---|---:|---:|---:|---:|")
    for path in args.models:
        name, *middle, _seed, _steps = path.stem.split("-")
        recipe = RECIPES["-".join(middle)]
        cls = {"tqc": TQC, "sac": SAC, None: PPO}[recipe.off_policy]
        model = cls.load(path, device="cpu")
        env = recipe_env(name, reference, recipe.gait_periods)
        for index, seed in enumerate(seeds):
            score, end, peak = episode(model, env, seed)
            print(f"| {path.stem} | {index} | {score:.1f} | {end:.1f} | {peak:.1f} |", flush=True)
        env.close()


if __name__ == "__main__":
    main()
