"""What one PPO step costs: ``PPO.learn`` per environment step, env alone beside it.

The teachers' figures (docs/experts.md, benchmarks/teachers/README.md) price PPO
budgets in milliseconds per step. This measures that figure with the pipeline's
own pieces: ``cpd.experts.train.new_model`` on ``make_vec_env`` (the config's
PPO settings and physics, PPO from scratch), ``learn`` for ``--steps`` steps (a
whole number of rollouts, so every update is in), timed as process CPU and wall
time; then the same number of random-action env steps on a fresh env, so the
learner's share (rollout bookkeeping, policy passes, updates) is the
difference. One torch thread, as in an expert job. Run on a quiet core: the
figures are CPU-bound and another job on the same core inflates the wall time.

    .venv/bin/python benchmarks/ppo_step_time.py --object cube --steps 10000 \\
        --out benchmarks/teachers/ppo_step_time.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import platform
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import torch

from cpd.config import Config, load_config
from cpd.experts.train import make_vec_env, new_model
from cpd.sim.evaluate import make_env

FIELDS = (
    "date",
    "machine",
    "object",
    "substep_s",
    "steps",
    "learn_cpu_ms_per_step",
    "learn_wall_ms_per_step",
    "env_cpu_ms_per_step",
    "learner_share",
)


def cpu_model() -> str:
    """The CPU's model name (Linux), else the platform's machine type."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.machine()


def timed(work: object) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of calling ``work``."""
    cpu, wall = time.process_time(), time.perf_counter()
    work()  # type: ignore[operator]
    return time.process_time() - cpu, time.perf_counter() - wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--object", default="cube")
    parser.add_argument("--steps", type=int, default=10000)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = Config.from_dict(load_config(args.config))
    per_rollout = config.ppo.n_steps * config.ppo.n_envs
    steps = max(per_rollout, args.steps // per_rollout * per_rollout)
    ppo = dataclasses.replace(config.ppo, total_timesteps=steps)
    env = make_vec_env(args.object, config.physics, ppo)
    model = new_model(env, ppo, seed=0)
    learn_cpu, learn_wall = timed(lambda: model.learn(total_timesteps=steps))
    env.close()
    bare = make_env(args.object, config.physics)
    bare.reset(seed=0)
    rng = np.random.default_rng(0)

    def random_steps() -> None:
        for _ in range(steps):
            _, _, terminated, truncated, _ = bare.step(rng.uniform(-1, 1, bare.action_space.shape))
            if terminated or truncated:
                bare.reset()

    env_cpu, _ = timed(random_steps)
    bare.close()
    row = {
        "date": datetime.now(UTC).strftime("%Y-%m-%d"),
        "machine": cpu_model(),
        "object": args.object,
        "substep_s": config.physics.bullet_time_step,
        "steps": steps,
        "learn_cpu_ms_per_step": round(1000 * learn_cpu / steps, 2),
        "learn_wall_ms_per_step": round(1000 * learn_wall / steps, 2),
        "env_cpu_ms_per_step": round(1000 * env_cpu / steps, 2),
        "learner_share": round(1 - env_cpu / learn_cpu, 3),
    }
    print(", ".join(f"{k} {v}" for k, v in row.items()))
    if args.out is not None:
        new = not args.out.exists()
        with args.out.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, fieldnames=FIELDS)
            if new:
                writer.writeheader()
            writer.writerow(row)


if __name__ == "__main__":
    main()
