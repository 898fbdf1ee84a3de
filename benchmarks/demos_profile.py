"""Where a demonstrations job's time goes, against the env's own episodes.

Runs the real ``cpd.demos.sample.sample_demos`` of one selected expert (the default
tree's, unless ``--model`` names another) for ``--episodes`` episodes at the config's
physics, then writes them with the real ``write_demos``, and splits the wall time with
timers around the real calls: resets, ``stepSimulation``, the env's Python around it
(``env.step`` minus the physics), expert inference (the Gaussian's mean and log-std),
the rest of the sampling loop (noise, appends) and the HDF5 write. The floor is as
many episodes of the env alone (actions from a fixed table, no policy, resets
included), measured here: the issue's bound is demonstrations >= 0.9 of the env's own
episodes per second. One thread.

    .venv/bin/python benchmarks/demos_profile.py [--object cube] [--episodes 50]
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import tempfile
import time
from pathlib import Path

import numpy as np
import torch
from continual_profile import Clocks  # benchmarks/, beside this script

import cpd.demos.sample as sample_module
from cpd.config import Config, load_config
from cpd.demos.format import write_demos
from cpd.sim import EPISODE_STEPS
from cpd.sim.bullet import pybullet as p
from cpd.sim.env import InHandRotationEnv
from cpd.sim.evaluate import make_env
from cpd.store.inputs import load_model


def env_episode_seconds(object_name: str, physics, episodes: int) -> float:
    """Seconds per episode of the env alone: a reset, then 100 steps of table actions."""
    env = make_env(object_name, physics)
    table = np.random.default_rng(0).uniform(-1, 1, (EPISODE_STEPS, env.action_space.shape[0]))
    table = table.astype(np.float32)
    start = time.perf_counter()
    for i in range(episodes):
        env.reset(seed=i)
        for action in table:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
    seconds = (time.perf_counter() - start) / episodes
    env.close()
    return seconds


def profile(object_name: str, model: Path, config: Config, episodes: int) -> dict[str, float]:
    clocks = Clocks()
    start = time.perf_counter()
    policy = load_model(model, "select_expert").policy
    loading = time.perf_counter() - start
    with contextlib.ExitStack() as stack:
        stack.enter_context(clocks.wrap(sample_module, "_gaussian", "expert inference"))
        stack.enter_context(clocks.wrap(InHandRotationEnv, "reset", "resets"))
        stack.enter_context(clocks.wrap(p, "stepSimulation", "stepSimulation"))
        stack.enter_context(clocks.wrap(InHandRotationEnv, "step", "env.step"))
        stack.enter_context(clocks.nested(InHandRotationEnv, "step", "stepSimulation"))
        start = time.perf_counter()
        demos = sample_module.sample_demos(
            policy,
            functools.partial(make_env, object_name, config.physics),
            episodes,
            config.demos.seed,
            object_name=object_name,
        )
        sampling = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        write_demos(Path(tmp) / "demos.h5", demos, {"seed": 0}, max_episode_steps=EPISODE_STEPS)
        writing = time.perf_counter() - start
    s = clocks.seconds
    return {
        "model loading": loading,
        "sampling": sampling,
        "resets": s["resets"],
        "stepSimulation": s["stepSimulation in step"],
        "env Python": s["env.step"] - s["stepSimulation in step"],
        "expert inference": s["expert inference"],
        "rest of loop": sampling - s["resets"] - s["env.step"] - s["expert inference"],
        "HDF5 write": writing,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--object", default="cube")
    parser.add_argument(
        "--model", type=Path, default=None, help="a selected_model.zip (default: the config's)"
    )
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = Config.from_dict(load_config(args.config))
    results = Path(load_config(args.config)["results_dir"])
    model = args.model or results / "experts" / args.object / "selected_model.zip"
    r = profile(args.object, model, config, args.episodes)
    floor = env_episode_seconds(args.object, config.physics, args.episodes)
    per_episode = r["sampling"] / args.episodes
    print(f"{args.object}, {args.episodes} episodes, model {model}")
    print(f"env alone: {floor:.3f} s per episode (reset included)")
    ratio = floor / per_episode
    print(f"demonstrations: {per_episode:.3f} s per episode; env / demos = {ratio:.3f}")
    inside = r["stepSimulation"] / r["sampling"]
    print(f"inside stepSimulation: {inside:.3f} of the sampling")
    print("| " + " | ".join(r) + " |")
    print("|---" * len(r) + "|")
    print("| " + " | ".join(f"{v:.2f}" for v in r.values()) + " |")


if __name__ == "__main__":
    main()
