"""Is a policy's score a rotation in the hand, or the object tumbling over?

The task score sums the object's Euler yaw, which also moves when the object
tips over. For each episode of ``evaluate_expert`` (the same reset seeds, so
the scores equal ``scores.csv``'s) this prints the score and the tilt of the
object's own z axis from where it started: at the end and the largest on the
way. A score made with a tilt near 90 degrees or more is a tumble, not an
in-hand rotation about the vertical.

    python benchmarks/tumble_check.py [--results results] [--objects cube teddy] \\
        [--model PATH --objects NAME] [--bullet-time-step 0.001 --solver-iterations 20]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from cpd.config import Config, load_config
from cpd.seeds import expert_evaluation_seed
from cpd.sim.bullet import pybullet as p
from cpd.sim.evaluate import episode_seeds, make_env
from cpd.store.inputs import load_model


def _up_axis(env) -> np.ndarray:
    scene = env.unwrapped.scene
    _, orientation = p.getBasePositionAndOrientation(scene.object_id, physicsClientId=scene.client)
    return np.array(p.getMatrixFromQuaternion(orientation)).reshape(3, 3)[:, 2]


def episode(model, env, seed: int) -> tuple[float, float, float]:
    """Score, end tilt and largest tilt (degrees) of one deterministic episode."""
    obs, _ = env.reset(seed=seed)
    start = _up_axis(env)
    tilts, done, info = [], False, {"score": 0.0}
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(np.asarray(action, np.float32))
        cosine = float(np.clip(_up_axis(env) @ start, -1.0, 1.0))
        tilts.append(math.degrees(math.acos(cosine)))
        done = terminated or truncated
    return float(info["score"]), tilts[-1], max(tilts)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--results", type=Path, default=Path("results"))
    parser.add_argument("--objects", nargs="+", default=None)
    parser.add_argument("--model", type=Path, default=None, help="one model instead of experts")
    parser.add_argument("--bullet-time-step", type=float, default=None)
    parser.add_argument("--solver-iterations", type=int, default=None)
    args = parser.parse_args()
    config = Config.from_dict(load_config(args.config))
    physics = config.physics
    if args.bullet_time_step is not None:
        physics = dataclasses.replace(physics, bullet_time_step=args.bullet_time_step)
    if args.solver_iterations is not None:
        physics = dataclasses.replace(physics, solver_iterations=args.solver_iterations)
    objects = args.objects or list(config.objects)
    seeds = episode_seeds(expert_evaluation_seed(config.eval.seed), config.eval.episodes)
    print(f"physics: substep {physics.bullet_time_step} s, solver {physics.solver_iterations}")
    print("| object | episode | score | end tilt | max tilt |")
    print("|---|---:|---:|---:|---:|")
    for name in objects:
        path = args.model or args.results / "experts" / name / "selected_model.zip"
        model = load_model(path, "select_expert")
        env = make_env(name, physics)
        for index, seed in enumerate(seeds):
            score, end, peak = episode(model, env, seed)
            print(f"| {name} | {index} | {score:.1f} | {end:.1f} | {peak:.1f} |", flush=True)
        env.close()


if __name__ == "__main__":
    main()
