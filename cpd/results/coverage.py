"""Synthetic scores with a known truth: does the 95% interval cover 95%, and do the
verdicts err at most as often as they promise? Used by tests/test_stats.py and
benchmarks/coverage.py.

Scores follow the workflow's design: ``y[s, r, k] = truth[s] + run[s, r] + start[s, k]
+ noise[s, r, k]`` for setting ``s``, run ``r`` (a training seed, shared by the
settings: its effects are correlated across them) and evaluation start ``k``
(the same starts in every run). The estimand is the expected score over runs on
these starts, so the truth of a replicate includes its start effects.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cpd.results import findings, stats


@dataclass(frozen=True)
class Noise:
    """Standard deviations (degrees) of the run, start and episode terms."""

    run: float
    start: float
    episode: float
    run_correlation: float = 0.5  # between settings, of the run term (shared seeds)


STRUCTURES = {
    "episode-dominated": Noise(run=5.0, start=0.0, episode=30.0),
    "run and episode equal": Noise(run=8.0, start=0.0, episode=8.0),
    "shared starts": Noise(run=5.0, start=21.0, episode=8.0),
}


def simulate(
    noise: Noise, n_settings: int, n_runs: int, n_episodes: int, reps: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray]:
    """``reps`` replicates of run-level means (reps, settings, runs) and their truths
    (reps, settings) when every setting's true mean is 0."""
    c = noise.run_correlation
    shared = rng.normal(size=(reps, 1, n_runs))
    own = rng.normal(size=(reps, n_settings, n_runs))
    run = noise.run * (np.sqrt(c) * shared + np.sqrt(1 - c) * own)
    start = noise.start * rng.normal(size=(reps, n_settings, 1, n_episodes))
    episode = noise.episode * rng.normal(size=(reps, n_settings, n_runs, n_episodes))
    scores = run[..., None] + start + episode
    return scores.mean(axis=-1), start.mean(axis=(-1, -2))


def coverage(noise: Noise, n_runs: int, n_episodes: int = 5, reps: int = 2000, seed: int = 0):
    """Share of replicates whose 95% interval covers the truth: one setting's mean (a table
    cell) and a paired difference of two settings (a component)."""
    rng = np.random.default_rng(seed)
    means, truth = simulate(noise, 2, n_runs, n_episodes, reps, rng)
    _, low, high, _ = stats.t_bounds(means[:, 0])
    cell = np.mean((low <= truth[:, 0]) & (truth[:, 0] <= high))
    diff = means[:, 0] - means[:, 1]
    diff_truth = truth[:, 0] - truth[:, 1]
    _, low, high, _ = stats.t_bounds(diff)
    return float(cell), float(np.mean((low <= diff_truth) & (diff_truth <= high)))


def boundary_rates(
    noise: Noise,
    n_runs: int,
    n_components: int = 4,
    clear: int = 0,
    n_episodes: int = 5,
    reps: int = 2000,
    seed: int = 0,
) -> tuple[float, float]:
    """False "reproduced" and "not reproduced" rates of the verdict rule
    (:func:`cpd.results.findings.resolve`) at the boundary: every component exactly 0
    but the last ``clear`` ones, which lie far above it (the worst case of "reproduced"
    is one component at 0, the rest certain). Each component is the difference of a
    setting and a shared reference."""
    rng = np.random.default_rng(seed)
    means, truth = simulate(noise, n_components + 1, n_runs, n_episodes, reps, rng)
    centred = means - truth[..., None]  # the starts' effects are part of the truth
    values = centred[:, 1:] - centred[:, :1]  # (reps, components, runs)
    if clear:
        values[:, -clear:] += 1000.0
    if clear:
        values[:, -clear:] += 1000.0
    reproduced, not_reproduced = findings.resolve(values)
    return float(reproduced.mean()), float(not_reproduced.mean())
