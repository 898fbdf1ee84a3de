"""A gait primitive plus a learned residual: PPO on top of a CMA-ES gait (``gait_search.py``).

The executed action is ``clip(gait(t) + scale * r, -1, 1)``, ``r`` the PPO
policy's action in [-1, 1] (so ``scale`` bounds what the residual can change),
and the observation carries the gait's clock (``gait_periods = (T,)``) so the
residual knows the phase. The policy is the config's PPO (``config.yaml``:
hyper-parameters, reward scale) at the reference physics with the snapshot
reset; a zero residual is the primitive itself, so training starts from the
gait's score. Every ``--eval-every`` steps the deterministic policy is scored
on the experts' 10 evaluation starts at the reference physics (settling reset):
the paper's score and the upright score, with the CPU seconds spent training
(evaluations excluded). Rows are appended to ``--out``.

    python benchmarks/gait_residual.py --gait benchmarks/teachers/gait.cube-T20-s0.npy \\
        --object cube --period 20 --steps 100000 --out benchmarks/teachers/residual.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from cpd.config import Config, load_config
from cpd.experts.gait import Gait
from cpd.experts.train import new_model
from cpd.seeds import expert_evaluation_seed
from cpd.sim import ENV_ID
from cpd.sim.evaluate import episode_seeds


class ResidualGait(gym.Wrapper):
    """Executes ``clip(gait(t) + scale * action, -1, 1)``; ``t`` the steps since reset."""

    def __init__(self, env: gym.Env, gait: Gait, scale: float) -> None:
        super().__init__(env)
        self.gait, self.scale, self.t = gait, scale, 0

    def reset(self, **kwargs: Any):
        self.t = 0
        return self.env.reset(**kwargs)

    def step(self, action: np.ndarray):
        residual = np.clip(np.asarray(action, np.float64), -1.0, 1.0) * self.scale
        executed = np.clip(self.gait.action(self.t) + residual, -1.0, 1.0).astype(np.float32)
        self.t += 1
        return self.env.step(executed)


def make(object_name: str, physics: dict, gait: Gait, scale: float) -> gym.Env:
    # The gait's own clock replaces the config's (physics.gait_clock).
    env = gym.make(ENV_ID, object=object_name, **{**physics, "gait_periods": (gait.period,)})
    return ResidualGait(env, gait, scale)


def score(model, env: gym.Env, seeds: list[int]) -> tuple[float, float]:
    scores = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        done, info = False, {}
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        scores.append((info["score"], info["upright_score"]))
    array = np.asarray(scores)
    return float(array[:, 0].mean()), float(array[:, 1].mean())


class Evaluate(BaseCallback):
    """Score every ``every`` steps; training CPU time excludes the evaluations."""

    def __init__(self, every: int, report) -> None:
        super().__init__()
        self.every, self.report, self.next = every, report, every

    def _on_step(self) -> bool:
        if self.num_timesteps >= self.next:
            self.next += self.every
            self.report(self.num_timesteps)
        return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--gait", required=True, help="a .npy of gait_search.py")
    parser.add_argument("--object", default="cube")
    parser.add_argument("--period", type=int, default=20)
    parser.add_argument("--scale", type=float, default=0.5, help="residual bound")
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--eval-every", type=int, default=10_000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = Config.from_dict(load_config(args.config))
    gait = Gait.from_vector(args.period, np.load(args.gait))
    reference = config.physics.reference()
    training = dataclasses.replace(reference, reset_mode="snapshot").env_kwargs()
    scale = config.ppo.reward_scale

    def training_env() -> gym.Env:
        env = Monitor(make(args.object, training, gait, args.scale))
        return gym.wrappers.TransformReward(env, lambda r: r * scale)

    venv = DummyVecEnv([training_env])
    venv.seed(args.seed)
    model = new_model(venv, config.ppo, args.seed)
    check = make(args.object, reference.env_kwargs(), gait, args.scale)
    seeds = episode_seeds(expert_evaluation_seed(config.eval.seed), 10)
    out = Path(args.out)
    fields = ["object", "period", "scale", "seed", "steps", "train_cpu_s", "score", "upright"]
    new = not out.exists()
    handle = out.open("a", newline="")
    writer = csv.DictWriter(handle, fieldnames=fields)
    if new:
        writer.writeheader()
    spent = {"eval": 0.0}
    start = time.process_time()

    def report(steps: int) -> None:
        before = time.process_time()
        train_cpu_s = before - start - spent["eval"]
        paper, upright = score(model, check, seeds)
        spent["eval"] += time.process_time() - before
        row = {
            "object": args.object,
            "period": args.period,
            "scale": args.scale,
            "seed": args.seed,
            "steps": steps,
            "train_cpu_s": round(train_cpu_s, 1),
            "score": round(paper, 2),
            "upright": round(upright, 2),
        }
        writer.writerow(row)
        handle.flush()
        print(", ".join(f"{k} {v}" for k, v in row.items()), flush=True)

    report(0)
    model.learn(args.steps, callback=Evaluate(args.eval_every, report))
    handle.close()


if __name__ == "__main__":
    main()
