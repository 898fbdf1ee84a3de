"""Gait primitives: periodic open-loop torque cycles found by CMA-ES.

PPO from scratch plateaus at one stroke of the fingers (the cube near 85° in
100k steps); a regrasping cycle is hard to discover by Gaussian exploration but
easy to write down. A gait is a Fourier series of period ``T`` env steps per
torque, squashed into the action box,
``a_j(t) = tanh(c_j + sum_k [u_jk cos(2 pi k t / T) + v_jk sin(2 pi k t / T)])``,
and CMA-ES (the ``cma`` package) maximises its mean ``objective`` (by default
the upright score: a gait that tumbles the object earns nothing) over ``starts``
perturbed starts, drawn afresh every generation and shared by the generation's
candidates (common random numbers), so a gait that works from one start only
cannot win. Every ``check_every`` generations the distribution's mean is scored
on ``check_episodes`` starts of its own (never the experts' evaluation episodes,
which would bias the expert's score); the best check is the gait, because later
generations can be worse (the cube: 84° at generation 10, 62° at 20).
"""

from __future__ import annotations

import csv
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cpd.config import GaitConfig, PhysicsConfig
from cpd.seeds import GAIT_CHECK_STREAM, derive_seed
from cpd.sim.evaluate import episode_seeds, make_env
from cpd.store.provenance import Provenance, atomic_path, write_json

log = logging.getLogger(__name__)

ACTION_DIM = 8


@dataclass(frozen=True)
class Gait:
    """A periodic open-loop action sequence (see the module docstring)."""

    period: int
    params: np.ndarray  # (8, 2K + 1): offset, then a (cos, sin) coefficient pair per harmonic

    @classmethod
    def from_vector(cls, period: int, vector: np.ndarray) -> Gait:
        return cls(period, np.asarray(vector, np.float64).reshape(ACTION_DIM, -1))

    @property
    def harmonics(self) -> int:
        return (self.params.shape[1] - 1) // 2

    def action(self, t: int) -> np.ndarray:
        """The torques at step ``t`` after a reset, in [-1, 1]."""
        phase = 2.0 * np.pi * np.arange(1, self.harmonics + 1) * t / self.period
        basis = np.concatenate([[1.0], np.column_stack([np.cos(phase), np.sin(phase)]).ravel()])
        return np.tanh(self.params @ basis).astype(np.float32)

    def to_dict(self) -> dict[str, Any]:
        return {"period": self.period, "params": self.params.tolist()}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Gait:
        return cls(int(data["period"]), np.asarray(data["params"], np.float64))


def read_gait(path: Path) -> Gait:
    """The gait of a ``gait.json`` written by :func:`search_gait`."""
    return Gait.from_dict(json.loads(Path(path).read_text())["gait"])


def rollout(env: gym.Env, gait: Gait, seed: int) -> tuple[float, float]:
    """One episode of ``gait`` from reset seed ``seed``: (score, upright score), degrees."""
    env.reset(seed=seed)
    info: dict[str, Any] = {}
    for t in range(env.spec.max_episode_steps):
        _, _, terminated, truncated, info = env.step(gait.action(t))
        if terminated or truncated:
            break
    return float(info["score"]), float(info["upright_score"])


def mean_scores(env: gym.Env, gait: Gait, seeds: list[int]) -> tuple[float, float]:
    """Mean (score, upright score) of ``gait`` over the episodes of ``seeds``."""
    scores = np.array([rollout(env, gait, seed) for seed in seeds])
    return float(scores[:, 0].mean()), float(scores[:, 1].mean())


@dataclass(frozen=True)
class GaitFiles:
    """The outputs of one gait search."""

    gait: Path  # JSON: the gait, its checks, provenance
    generations: Path  # CSV: one row per generation


OBJECTIVES = ("score", "upright_score")
"""What :func:`mean_scores` returns, in order; ``gait.objective`` names one."""

GENERATION_FIELDS = [
    "generation",
    "episodes",
    "mean_objective",
    "best_objective",
    "check_score",
    "check_upright_score",
]


def search_gait(
    object_name: str,
    seed: int,
    gait_config: GaitConfig,
    physics: PhysicsConfig,
    files: GaitFiles,
    provenance: Provenance,
) -> Gait:
    """Find the gait of one expert (object, seed) by CMA-ES and write ``files``.

    Deterministic for equal inputs: CMA-ES is seeded with ``seed + 1`` (``cma``
    treats 0 as "from the clock"), the starts of generation ``g`` come from a
    NumPy generator seeded with ``seed``, the checks' starts from
    ``derive_seed(seed, GAIT_CHECK_STREAM)``. The observation's gait clock is
    not used (the gait is open loop), so the env is the config's own.
    """
    import cma  # the search's own dependency; importing cpd never needs it

    env = make_env(object_name, physics)
    check_seeds = episode_seeds(derive_seed(seed, GAIT_CHECK_STREAM), gait_config.check_episodes)
    options = {"seed": seed + 1, "popsize": gait_config.popsize, "verbose": -9}
    strategy = cma.CMAEvolutionStrategy(np.zeros(gait_config.n_params), gait_config.sigma, options)
    rng = np.random.default_rng(seed)
    objective = OBJECTIVES.index(gait_config.objective)
    rows: list[dict[str, Any]] = []
    checks: list[dict[str, Any]] = []
    best_fitness, episodes, start = -np.inf, 0, time.monotonic()
    best: tuple[float, Gait] | None = None
    try:
        for generation in range(1, gait_config.generations + 1):
            seeds = [int(s) for s in rng.integers(0, 2**31, gait_config.starts)]
            candidates = strategy.ask()
            fitness = [
                mean_scores(env, Gait.from_vector(gait_config.period, c), seeds)[objective]
                for c in candidates
            ]
            episodes += len(candidates) * len(seeds)
            strategy.tell(candidates, [-f for f in fitness])
            best_fitness = max(best_fitness, *fitness)
            row: dict[str, Any] = {
                "generation": generation,
                "episodes": episodes,
                "mean_objective": round(float(np.mean(fitness)), 3),
                "best_objective": round(float(best_fitness), 3),
                "check_score": "",
                "check_upright_score": "",
            }
            if generation % gait_config.check_every == 0 or generation == gait_config.generations:
                # The distribution's mean: less lucky than the best single candidate.
                mean_gait = Gait.from_vector(gait_config.period, np.array(strategy.mean))
                score, upright = mean_scores(env, mean_gait, check_seeds)
                row["check_score"], row["check_upright_score"] = round(score, 3), round(upright, 3)
                checks.append({"generation": generation, "score": score, "upright_score": upright})
                if best is None or (score, upright)[objective] > best[0]:
                    best = ((score, upright)[objective], mean_gait)
            rows.append(row)
            # The wall time goes to the log only: the CSV is the same bytes on every run.
            wall_s = time.monotonic() - start
            _log_progress(object_name, seed, generation, gait_config.generations, row, wall_s)
    finally:
        env.close()
    assert best is not None  # the last generation is always checked
    with atomic_path(files.generations) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=GENERATION_FIELDS)
        writer.writeheader()
        writer.writerows(rows)
    chosen = max(checks, key=lambda check: check[gait_config.objective])
    write_json(
        files.gait,
        {
            "provenance": provenance.to_dict(),
            "gait": best[1].to_dict(),
            "chosen_generation": chosen["generation"],
            "check_score": chosen["score"],
            "check_upright_score": chosen["upright_score"],
            "objective": gait_config.objective,
            "checks": checks,
            "episodes": episodes,
        },
    )
    log.info(
        "gait %s seed %d: generation %d checked best (%s), %.1f deg (upright %.1f) on %d starts",
        object_name,
        seed,
        chosen["generation"],
        gait_config.objective,
        chosen["score"],
        chosen["upright_score"],
        len(check_seeds),
    )
    return best[1]


def _log_progress(
    object_name: str,
    seed: int,
    generation: int,
    generations: int,
    row: dict[str, Any],
    wall_s: float,
) -> None:
    rate = generation / max(wall_s, 1e-9)
    check = ""
    if row["check_score"] != "":
        check = f", check {row['check_score']:.1f} deg (upright {row['check_upright_score']:.1f})"
    log.info(
        "gait %s seed %d: generation %d/%d, objective mean %.1f, best %.1f deg%s;"
        " %.2f generations/min, ETA %.0f s",
        object_name,
        seed,
        generation,
        generations,
        row["mean_objective"],
        row["best_objective"],
        check,
        60 * rate,
        (generations - generation) / rate,
    )
