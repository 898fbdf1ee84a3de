"""Where an expert's training time goes: env steps, policy passes, learner updates,
evaluations, checkpoints.

Runs ``cpd.experts.train.train_expert`` (the pipeline's own function) for a short
budget with the config's PPO and physics (with ``--gait``, the default recipe: a
PPO residual over that gait), and splits its wall time with timers around the real
calls (a profiler's per-call cost would inflate SB3's many small calls): the
training env's steps (and the ``stepSimulation`` inside them), the policy's forward
passes while collecting rollouts, ``PPO.train``, the evaluations and
``Checkpoints.save``; what is left is SB3's rollout bookkeeping (buffer, callbacks)
and logging. Each component is then scaled by how often the config's full budget
runs it: a step per env step, an update and a checkpoint per rollout of
``n_steps``, an evaluation per ``eval_every`` (plus the first and the final one).
One thread.

    .venv/bin/python benchmarks/expert_time.py --object cube --steps 2000 \
        --gait results/experts/cube/seed0/gait.json
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import tempfile
import time
from pathlib import Path

from continual_profile import Clocks  # benchmarks/, beside this script
from stable_baselines3 import PPO
from stable_baselines3.common.policies import ActorCriticPolicy

import cpd.experts.train as train_module
from cpd.config import Config, GaitConfig, load_config
from cpd.experts.checkpoints import Checkpoints
from cpd.experts.gait import read_gait
from cpd.sim.bullet import pybullet as p
from cpd.sim.env import InHandRotationEnv
from cpd.store.provenance import make_provenance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--object", default="cube")
    parser.add_argument("--steps", type=int, default=2000, help="profiled budget")
    parser.add_argument("--gait", type=Path, default=None, help="a gait.json: train a residual")
    args = parser.parse_args()
    config = Config.from_dict(load_config(args.config))
    full = config.ppo
    ppo = dataclasses.replace(full, total_timesteps=args.steps, eval_every=full.n_steps)
    residual = None
    if args.gait is not None:
        gait = GaitConfig.from_dict(load_config(args.config)["gait"])
        residual = train_module.Residual(
            read_gait(args.gait), config.physics.gait_clock, gait.residual_scale
        )
    clocks = Clocks()
    with tempfile.TemporaryDirectory() as tmp, contextlib.ExitStack() as stack:
        out = Path(tmp)
        names = ("best.zip", "final.zip", "evaluations.csv", "meta.json", "timing.json", "top.zip")
        files = train_module.ExpertFiles(*(out / name for name in names))
        provenance = make_provenance("train_expert", {"ppo": dataclasses.asdict(ppo)}, "probe")
        stack.enter_context(clocks.wrap(train_module._Evaluator, "__call__", "evaluations"))
        stack.enter_context(clocks.wrap(InHandRotationEnv, "step", "env.step"))
        stack.enter_context(clocks.wrap(p, "stepSimulation", "stepSimulation"))
        stack.enter_context(clocks.nested(InHandRotationEnv, "step", "stepSimulation"))
        stack.enter_context(clocks.nested(train_module._Evaluator, "__call__", "env.step"))
        stack.enter_context(clocks.nested(train_module._Evaluator, "__call__", "stepSimulation"))
        stack.enter_context(clocks.wrap(ActorCriticPolicy, "forward", "policy passes"))
        stack.enter_context(clocks.wrap(PPO, "train", "learner updates"))
        stack.enter_context(clocks.wrap(Checkpoints, "save", "checkpoints"))
        start = time.perf_counter()
        train_module.train_expert(
            args.object, 0, ppo, config.physics, files, out / "ckpt", provenance, residual=residual
        )
        total = time.perf_counter() - start
    s, calls = clocks.seconds, clocks.calls
    # The evaluations' own env steps stay in "evaluations"; the training's are the rest.
    env_s = s["env.step"] - s["env.step in __call__"]
    physics_s = s["stepSimulation in step"] - s["stepSimulation in __call__"]
    rollouts = args.steps // full.n_steps
    full_rollouts = full.total_timesteps // full.n_steps
    evaluations = calls["evaluations"]
    full_evaluations = full.total_timesteps // full.eval_every + (evaluations - rollouts)
    rows = {
        "env steps: stepSimulation": (physics_s, args.steps, full.total_timesteps),
        "env steps: the env's Python": (env_s - physics_s, args.steps, full.total_timesteps),
        "policy passes (rollouts)": (s["policy passes"], args.steps, full.total_timesteps),
        "learner updates": (s["learner updates"], rollouts, full_rollouts),
        "evaluations": (s["evaluations"], evaluations, full_evaluations),
        "checkpoints": (s["checkpoints"], calls["checkpoints"], full_rollouts),
    }
    rest = total - sum(seconds for seconds, _, _ in rows.values())
    rows["rest (SB3 rollout bookkeeping, callbacks, logging)"] = (
        rest,
        args.steps,
        full.total_timesteps,
    )
    print(f"profiled {args.steps} steps of {args.object}: {total:.1f} s wall")
    print(
        "| component | calls profiled | s profiled | per call, ms | calls at the config's "
        "budget | min there | share |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    scaled = {name: sec / n * full_n for name, (sec, n, full_n) in rows.items()}
    full_total = sum(scaled.values())
    for name, (seconds, n, full_n) in rows.items():
        print(
            f"| {name} | {n} | {seconds:.1f} | {1000 * seconds / n:.2f} | {full_n} | "
            f"{scaled[name] / 60:.1f} | {scaled[name] / full_total:.0%} |"
        )
    print(f"total at {full.total_timesteps} steps: {full_total / 60:.1f} min")


if __name__ == "__main__":
    main()
