"""Open-loop gait primitives found by CMA-ES: can a periodic, feed-forward cycle regrasp?

A gait is a Fourier series of period ``--period`` env steps per action
dimension, squashed into the action box:
``a_j(t) = tanh(c_j + sum_k [u_jk cos(2 pi k t / T) + v_jk sin(2 pi k t / T)])``
(``--harmonics`` K, so 8 (2K + 1) parameters). CMA-ES (the ``cma`` package)
maximises a robust objective: the mean score over ``--starts`` perturbed starts
at the reference physics (the config's ``init_noise``, snapshot reset), drawn
fresh every generation and shared by its candidates (common random numbers),
so a gait that only works from one start cannot win. Every ``--check-every``
generations the best-so-far mean is checked on 10 fresh starts with the
settling reset (``evaluate_expert``'s episodes), the paper's score and the
upright score (yaw while the object's tilt stays below 30 degrees) side by
side. Rows are appended to ``--out`` as they are measured; the distribution
mean's parameters at each check go beside it (``.npy``). The workflow's own
search (``cpd.experts.gait``, rule ``search_gait``) scores on the config's physics
and checks on starts of its own; this one measures at the reference physics.

    python benchmarks/gait_search.py --object cube --period 20 --generations 60 \\
        --out benchmarks/teachers/gait.csv
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import time
from pathlib import Path

import cma
import gymnasium as gym
import numpy as np

from cpd.config import Config, PhysicsConfig, load_config
from cpd.experts.gait import ACTION_DIM, Gait, mean_scores
from cpd.seeds import expert_evaluation_seed
from cpd.sim import ENV_ID
from cpd.sim.evaluate import episode_seeds


def search(args: argparse.Namespace) -> None:
    config = Config.from_dict(load_config(args.config))
    reference: PhysicsConfig = config.physics.reference()
    train_env = gym.make(
        ENV_ID,
        object=args.object,
        **dataclasses.replace(reference, reset_mode="snapshot").env_kwargs(),
    )
    check_env = gym.make(ENV_ID, object=args.object, **reference.env_kwargs())
    check_seeds = episode_seeds(expert_evaluation_seed(config.eval.seed), 10)
    n_params = ACTION_DIM * (2 * args.harmonics + 1)
    options = {"seed": args.seed + 1, "popsize": args.popsize, "verbose": -9}
    strategy = cma.CMAEvolutionStrategy(np.zeros(n_params), args.sigma, options)
    rng = np.random.default_rng(args.seed)
    out = Path(args.out)
    fields = [
        "object",
        "period",
        "harmonics",
        "seed",
        "generation",
        "episodes",
        "cpu_s",
        "train_score",
        "best_train_score",
        "check_score",
        "check_upright_score",
    ]
    new = not out.exists()
    best_score = -np.inf
    episodes, cpu_start = 0, time.process_time()
    with out.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=fields)
        if new:
            writer.writeheader()
        for generation in range(1, args.generations + 1):
            seeds = [int(s) for s in rng.integers(0, 2**31, args.starts)]
            candidates = strategy.ask()
            fitness = [
                mean_scores(train_env, Gait.from_vector(args.period, c), seeds)[0]
                for c in candidates
            ]
            episodes += len(candidates) * len(seeds)
            strategy.tell(candidates, [-f for f in fitness])
            best_score = max(best_score, *fitness)
            row = {
                "object": args.object,
                "period": args.period,
                "harmonics": args.harmonics,
                "seed": args.seed,
                "generation": generation,
                "episodes": episodes,
                "cpu_s": round(time.process_time() - cpu_start, 1),
                "train_score": round(float(np.mean(fitness)), 2),
                "best_train_score": round(best_score, 2),
                "check_score": "",
                "check_upright_score": "",
            }
            if generation % args.check_every == 0 or generation == args.generations:
                # The distribution's mean: less lucky than the best single candidate.
                mean_gait = Gait.from_vector(args.period, strategy.mean)
                score, upright = mean_scores(check_env, mean_gait, check_seeds)
                row["check_score"], row["check_upright_score"] = round(score, 2), round(upright, 2)
                np.save(
                    out.with_suffix(f".{args.object}-T{args.period}-s{args.seed}.npy"),
                    strategy.mean,
                )
            writer.writerow(row)
            handle.flush()
            print(", ".join(f"{k} {v}" for k, v in row.items() if v != ""), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--config", default="config.yaml")
    parser.add_argument("--object", default="cube")
    parser.add_argument("--period", type=int, default=20, help="gait period, env steps")
    parser.add_argument("--harmonics", type=int, default=2)
    parser.add_argument("--starts", type=int, default=4, help="perturbed starts per candidate")
    parser.add_argument("--popsize", type=int, default=12)
    parser.add_argument("--sigma", type=float, default=0.8, help="CMA-ES initial step size")
    parser.add_argument("--generations", type=int, default=60)
    parser.add_argument("--check-every", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True)
    search(parser.parse_args())


if __name__ == "__main__":
    main()
