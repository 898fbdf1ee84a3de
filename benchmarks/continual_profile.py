"""Where a continual run's time goes, on the default config, against its physics floor.

One real ``run_stream`` per strategy kind (no memory, replay, everything) on
demonstrations of the default config's shape (``demos.episodes`` episodes of 100
steps per object; synthetic transitions, since the training cost depends on the
data's size, not its values), evaluated with the config's physics and
``eval.episodes``. Its wall time is split by timers around the real calls:

- training (``distill``) against a plain torch loop over as many minibatches
  (the same rows, the actor's shape, the run's loss, Adadelta), measured here;
- evaluation: environment creation, resets, ``stepSimulation``, the env's Python
  around it (``env.step`` minus the physics), policy inference (``predict``), and
  the rest of the rollout loop;
- demonstration loading, and everything else (model files, scores, provenance).

The floor is the evaluation's env steps at the env's own step cost (rollouts of
each object with actions from a fixed table, no policy, measured here; every
object gets as many evaluation steps, so their mean) plus the plain loop's
time: the issue's bound is wall <= 1.2 x floor. One thread.

    .venv/bin/python benchmarks/continual_profile.py [--strategies Naive ReplayRP Cumulative]
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import tempfile
import time
from collections import defaultdict
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from distill_speed import plain_actor  # benchmarks/, beside this script

import cpd.distill.run as run_module
import cpd.sim.evaluate as evaluate_module
from cpd.config import Config, load_config
from cpd.demos.format import Demonstrations, write_demos
from cpd.distill.losses import ExpertTargets, get_loss
from cpd.sim import EPISODE_STEPS
from cpd.sim.bullet import pybullet as p
from cpd.sim.env import InHandRotationEnv
from cpd.sim.evaluate import make_env

MEMORY = {"Naive": None, "Cumulative": None, "ReplayRP": 100, "ReplayBR": 100, "ReplayEX": 100}


class Clocks:
    """Named accumulated wall times; ``wrap`` times every call of an attribute."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    @contextlib.contextmanager
    def wrap(self, owner: object, attribute: str, name: str) -> Iterator[None]:
        original = getattr(owner, attribute)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[name] += time.perf_counter() - start
                self.calls[name] += 1

        setattr(owner, attribute, timed)
        try:
            yield
        finally:
            setattr(owner, attribute, original)

    @contextlib.contextmanager
    def nested(self, owner: object, attribute: str, inner: str) -> Iterator[None]:
        """Also record how much of ``inner``'s time falls inside calls of ``attribute``."""
        original = getattr(owner, attribute)

        def timed(*args, **kwargs):
            before = self.seconds[inner]
            try:
                return original(*args, **kwargs)
            finally:
                self.seconds[f"{inner} in {attribute}"] += self.seconds[inner] - before

        setattr(owner, attribute, timed)
        try:
            yield
        finally:
            setattr(owner, attribute, original)


def synthetic_demos(object_name: str, episodes: int, obs_dim: int, act_dim: int, seed: int):
    rng = np.random.default_rng(seed)
    n = episodes * EPISODE_STEPS
    actions = rng.uniform(-1, 1, (n, act_dim)).astype(np.float32)
    return Demonstrations(
        object_name=object_name,
        obs=rng.standard_normal((n, obs_dim), dtype=np.float32),
        actions=actions,
        action_mean=actions.copy(),
        action_log_std=np.full_like(actions, -1.0),
        rewards=rng.standard_normal(n).astype(np.float32),
        episode=np.repeat(np.arange(episodes), EPISODE_STEPS),
        episode_return=rng.standard_normal(episodes),
        episode_score=rng.uniform(0, 200, episodes),
    )


def env_step_seconds(object_name: str, physics, steps: int = 500) -> float:
    """The env's own cost per step (physics and its Python), without a policy."""
    env = make_env(object_name, physics)
    table = np.random.default_rng(0).uniform(-1, 1, (EPISODE_STEPS, env.action_space.shape[0]))
    env.reset(seed=0)
    start = time.perf_counter()
    for i in range(steps):
        _, _, terminated, truncated, _ = env.step(table[i % EPISODE_STEPS].astype(np.float32))
        if terminated or truncated:
            env.reset(seed=i)
    seconds = (time.perf_counter() - start) / steps
    env.close()
    return seconds


def plain_loop_seconds(
    experiences: list[tuple[int, int]],
    epochs: int,
    obs_dim: int,
    act_dim: int,
    batch_size: int,
    loss: str,
) -> float:
    """A textbook torch loop over the run's own data sizes: per experience, ``(rows held,
    rows trained per epoch)``, ``epochs`` epochs of randperm and index into that many rows
    (cycling where replay trains on more rows than it holds), through an nn.Sequential
    64-64 tanh with a log-std parameter, the run's loss, Adadelta."""
    net = plain_actor(obs_dim, act_dim)
    log_std = torch.nn.Parameter(torch.zeros(act_dim))
    optimizer = torch.optim.Adadelta([*net.parameters(), log_std], lr=1.0)
    loss_fn = get_loss(loss)
    seconds = 0.0
    for held, per_epoch in experiences:
        obs, target = torch.randn(held, obs_dim), torch.randn(held, act_dim)
        target_log_std = torch.full_like(target, -1.0)
        start = time.perf_counter()
        for _ in range(epochs):
            order = torch.cat([torch.randperm(held) for _ in range(-(-per_epoch // held))])
            for rows in torch.split(order[:per_epoch], batch_size):
                mean = net(obs[rows])
                expert = ExpertTargets(target[rows], target[rows], target_log_std[rows])
                value = loss_fn(mean, log_std.expand_as(mean), expert)
                optimizer.zero_grad(set_to_none=True)
                value.backward()
                optimizer.step()
        seconds += time.perf_counter() - start
    return seconds


def data_sizes(run_dir: Path, result) -> list[tuple[int, int]]:
    """Per experience of a finished run, (rows held: current + memory, rows per epoch)."""
    held = json.loads((run_dir / "meta.json").read_text())["training_transitions"]
    per_epoch = [r.samples for r in result.train_log if r.epoch == 1]
    return [(h["current"] + h["memory"], n) for h, n in zip(held, per_epoch, strict=True)]


def profile(strategy: str, config, demo_paths: list[Path], out: Path) -> dict:
    clocks = Clocks()
    with contextlib.ExitStack() as stack:
        stack.enter_context(clocks.wrap(run_module, "distill", "training"))
        stack.enter_context(clocks.wrap(run_module, "load_checked_demos", "loading demos"))
        stack.enter_context(clocks.wrap(run_module, "evaluate_on_objects", "evaluation"))
        stack.enter_context(clocks.wrap(evaluate_module, "make_env", "env creation"))
        stack.enter_context(clocks.wrap(InHandRotationEnv, "reset", "resets"))
        stack.enter_context(clocks.wrap(p, "stepSimulation", "stepSimulation"))
        stack.enter_context(clocks.wrap(InHandRotationEnv, "step", "env.step"))
        stack.enter_context(clocks.nested(InHandRotationEnv, "step", "stepSimulation"))
        from stable_baselines3.common.base_class import BaseAlgorithm

        stack.enter_context(clocks.wrap(BaseAlgorithm, "predict", "policy inference"))
        student = importlib.import_module("cpd.distill.student")
        if hasattr(student, "DeterministicActor"):  # the evaluation's own predictor
            actor = student.DeterministicActor
            stack.enter_context(clocks.wrap(actor, "predict", "policy inference"))
        start = time.perf_counter()
        result = run_module.run_stream(
            demo_paths,
            strategy,
            MEMORY[strategy],
            config.distill.loss,
            0,
            config.distill,
            config.eval,
            config.physics,
            out / strategy,
            code="benchmark",
        )
        wall = time.perf_counter() - start
    s = clocks.seconds
    return {
        "wall": wall,
        "training": s["training"],
        "data sizes": data_sizes(out / strategy, result),
        "evaluation": s["evaluation"],
        "env creation": s["env creation"],
        "resets": s["resets"],
        "stepSimulation": s["stepSimulation in step"],
        "env Python": s["env.step"] - s["stepSimulation in step"],
        "policy inference": s["policy inference"],
        "eval steps": clocks.calls["env.step"],
        "loading demos": s["loading demos"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--strategies", nargs="+", default=["Naive", "ReplayRP", "Cumulative"])
    parser.add_argument("--episodes", type=int, default=None, help="demo episodes per object")
    args = parser.parse_args()
    torch.set_num_threads(1)
    config = Config.from_dict(load_config(args.config))
    episodes = args.episodes or config.demos.episodes
    env = make_env(config.objects[0], config.physics)
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        demo_paths = []
        for i, name in enumerate(config.objects):
            path = out / f"{name}.h5"
            write_demos(path, synthetic_demos(name, episodes, obs_dim, act_dim, i), {"seed": 0})
            demo_paths.append(path)
        # Every object is evaluated on as many steps, so the floor's cost per step is the
        # mean over the stream of each object's own.
        costs = {name: env_step_seconds(name, config.physics) for name in config.objects}
        step_s = float(np.mean(list(costs.values())))
        shown = ", ".join(f"{name} {1000 * s:.2f}" for name, s in costs.items())
        print(f"env step without a policy, ms: {shown}; mean {1000 * step_s:.2f}")
        header = "| strategy | wall s | floor s | wall / floor | training s | plain loop s "
        header += "| trainer / plain | evaluation s | env creation | resets | stepSimulation "
        header += "| env Python | inference | rest of rollout | loading demos | other |"
        print(header)
        print("|---" * 16 + "|")
        for strategy in args.strategies:
            r = profile(strategy, config, demo_paths, out)
            plain = plain_loop_seconds(
                r["data sizes"],
                config.distill.epochs,
                obs_dim,
                act_dim,
                config.distill.batch_size,
                config.distill.loss,
            )
            floor = r["eval steps"] * step_s + plain
            # Creation and resets include their own physics (the settle of the snapshot).
            rollout_rest = r["evaluation"] - r["env creation"] - r["resets"] - r["env Python"]
            rollout_rest -= r["stepSimulation"] + r["policy inference"]
            other = r["wall"] - r["training"] - r["evaluation"] - r["loading demos"]
            cells = [
                r["wall"],
                floor,
                r["wall"] / floor,
                r["training"],
                plain,
                plain / r["training"],
                r["evaluation"],
                r["env creation"],
                r["resets"],
                r["stepSimulation"],
                r["env Python"],
                r["policy inference"],
                rollout_rest,
                r["loading demos"],
                other,
            ]
            print(f"| {strategy} | " + " | ".join(f"{c:.2f}" for c in cells) + " |", flush=True)


if __name__ == "__main__":
    main()
