"""Where an expert's training time goes: env steps, learner updates, evaluations, checkpoints.

Profiles ``cpd.experts.train.train_expert`` (the pipeline's own function) for a
short budget with the config's PPO and physics, then scales each component by
how often the config's full budget runs it: env steps per step, a learner
update per rollout of ``n_steps``, an evaluation per ``eval_every`` (plus the
final one), a checkpoint per rollout. Components are the cumulative CPU time
of ``InHandRotationEnv.step`` (physics and observation), ``PPO.train``, the
evaluator and ``Checkpoints.save``; what is left is SB3's rollout bookkeeping
(policy forward passes, buffer) and logging.

    python benchmarks/expert_time.py --object cube --steps 6000
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import pstats
import tempfile
import time
from pathlib import Path

from cpd.config import Config, load_config
from cpd.experts.train import ExpertFiles, train_expert
from cpd.store.provenance import make_provenance

COMPONENTS = {
    "env steps": ("cpd/sim/env.py", "step"),
    "learner updates": ("stable_baselines3/ppo/ppo.py", "train"),
    "evaluations": ("cpd/experts/train.py", "__call__"),
    "checkpoints": ("cpd/experts/checkpoints.py", "save"),
}


def cumulative(stats: pstats.Stats, file_part: str, function: str) -> tuple[float, int]:
    """(cumulative seconds, calls) of the function ``function`` in a file ending ``file_part``."""
    seconds, calls = 0.0, 0
    for (filename, _, name), (_, n_calls, _, cum, _) in stats.stats.items():  # type: ignore[attr-defined]
        if (
            name == function
            and filename.endswith(file_part.split("/")[-1])
            and (file_part in filename or "/" not in file_part)
        ):
            seconds, calls = seconds + cum, calls + n_calls
    return seconds, calls


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--object", default="cube")
    parser.add_argument("--steps", type=int, default=6000, help="profiled budget")
    args = parser.parse_args()
    config = Config.from_dict(load_config(args.config))
    full = config.ppo
    ppo = dataclasses.replace(full, total_timesteps=args.steps, eval_every=full.n_steps)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        files = ExpertFiles(
            out / "best.zip",
            out / "final.zip",
            out / "evaluations.csv",
            out / "meta.json",
            out / "timing.json",
            out / "top.zip",
        )
        provenance = make_provenance("train_expert", {"ppo": dataclasses.asdict(ppo)}, "probe")
        profile = cProfile.Profile(time.process_time)
        profile.enable()
        train_expert(args.object, 0, ppo, config.physics, files, out / "ckpt", provenance)
        profile.disable()
    stats = pstats.Stats(profile)
    total = stats.total_tt  # type: ignore[attr-defined]
    measured = {name: cumulative(stats, *where) for name, where in COMPONENTS.items()}
    # env.step also runs inside evaluations: the training share is its mean per call
    # times the training steps; the evaluations' own steps stay in "evaluations".
    env_seconds, env_calls = measured["env steps"]
    measured["env steps"] = (env_seconds / env_calls * args.steps, args.steps)
    full_rollouts = full.total_timesteps // full.n_steps
    full_counts = {
        "env steps": full.total_timesteps,
        "learner updates": full_rollouts,
        "evaluations": full.total_timesteps // full.eval_every + 1,  # and the final model's
        "checkpoints": full_rollouts,
    }
    print(f"profiled {args.steps} steps of {args.object}: {total:.1f} CPU s")
    print(
        "| component | calls profiled | CPU s profiled | per call, s | calls at the config's "
        "budget | CPU min there | share |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|")
    rows, rest = [], total
    for name, (seconds, calls) in measured.items():
        rest -= seconds
        per_call = seconds / calls if calls else 0.0
        rows.append(
            (name, calls, seconds, per_call, full_counts[name], per_call * full_counts[name])
        )
    rows.append(
        (
            "rest (rollout bookkeeping, policy passes, logging)",
            args.steps,
            rest,
            rest / args.steps,
            full.total_timesteps,
            rest / args.steps * full.total_timesteps,
        )
    )
    full_total = sum(row[5] for row in rows)
    for name, calls, seconds, per_call, count, scaled in rows:
        print(
            f"| {name} | {calls} | {seconds:.1f} | {per_call:.4f} | {count} | "
            f"{scaled / 60:.1f} | {scaled / full_total:.0%} |"
        )
    print(f"total at {full.total_timesteps} steps: {full_total / 60:.1f} CPU min")


if __name__ == "__main__":
    main()
