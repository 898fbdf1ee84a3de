"""Closed-loop cost of a physics preset: trained experts scored under several physics.

For every object of a config's stream, the selected expert of a finished run
(``{results_dir}/experts/{object}/selected_model.zip``) is scored with the
evaluation episodes of ``evaluate_expert`` (deterministic actions, the same
reset seeds) at the config's physics, at the fast preset (substep 0.001 s, 20
solver iterations) and at the reference physics (substep 0.0004 s, 50
iterations, the settling reset). A policy whose score holds only at one of
them exploits that physics rather than rotating the object.

    python benchmarks/preset_transfer.py [--config config.yaml] [--episodes 5]
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path

from cpd.config import Config, load_config
from cpd.experts.select import load_expert
from cpd.seeds import expert_evaluation_seed
from cpd.sim.evaluate import evaluate_policy

FAST_PRESET = {"bullet_time_step": 0.001, "solver_iterations": 20, "reset_mode": "snapshot"}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--root", default=".", type=Path, help="directory holding results_dir")
    parser.add_argument("--episodes", type=int, default=5)
    args = parser.parse_args()
    raw = load_config(args.config)
    config = Config.from_dict(raw)
    physics = {
        "config": config.physics,
        "fast preset": dataclasses.replace(config.physics, **FAST_PRESET),
        "reference": config.physics.reference(),
    }
    seed = expert_evaluation_seed(config.eval.seed)
    print("| object | " + " | ".join(physics) + " |")
    print("|---|" + "---:|" * len(physics))
    for name in config.objects:
        model = load_expert(
            args.root / raw["results_dir"] / "experts" / name / "selected_model.zip"
        )
        scores = [
            evaluate_policy(model, name, settings, args.episodes, seed).mean_score
            for settings in physics.values()
        ]
        print(f"| {name} | " + " | ".join(f"{s:.1f}" for s in scores) + " |", flush=True)


if __name__ == "__main__":
    main()
