"""How many runs would decide a finding: power by simulation, with the estimates' uncertainty.

A finding is decided when it reads "reproduced" or "not reproduced"
(:func:`cpd.results.findings.decide`). Its components' run-level values are
modelled as multivariate normal with the measured means and covariance; for
each candidate number of runs, many experiments are simulated and pushed
through the same verdict rule, and the smallest count that decides at least
:data:`TARGET` of them is the answer. The measured means and covariance come
from few runs, so the same search is repeated on parametric-bootstrap redraws
of them: the spread of those answers is the answer's uncertainty.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cpd.results import stats
from cpd.results.findings import resolve

TARGET = 0.8
"""Power: the share of simulated experiments that must reach a verdict."""
RUN_GRID = (2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40, 50, 70, 100)
"""Candidate run counts; beyond the last the answer is "more than 100"."""


@dataclass(frozen=True)
class RunsNeeded:
    """Runs that decide a finding with :data:`TARGET` power; None: more than the grid's last."""

    point: int | None  # at the measured means and covariance
    low: int | None  # 5% and 95% over redraws of them
    high: int | None

    def shown(self) -> str:
        def text(n: int | None) -> str:
            return f"> {RUN_GRID[-1]}" if n is None else str(n)

        return f"{text(self.point)} (90% range {text(self.low)} to {text(self.high)})"


def _smallest(
    mean: np.ndarray, cov: np.ndarray, rng: np.random.Generator, n_sims: int
) -> int | None:
    for n in RUN_GRID:
        draws = rng.multivariate_normal(mean, cov, size=(n_sims, n), method="svd")
        reproduced, not_reproduced = resolve(np.swapaxes(draws, -1, -2))
        if (reproduced | not_reproduced).mean() >= TARGET:
            return n
    return None


def runs_needed(
    values: Sequence[np.ndarray], n_sims: int = 300, n_redraws: int = 40, seed: int = 0
) -> RunsNeeded | None:
    """Runs that would decide a finding whose components measured ``values`` (each (runs,)).

    None when fewer than two runs leave the spread unknown. Deterministic for a ``seed``.
    """
    data = np.stack([np.asarray(v, dtype=np.float64) for v in values], axis=-1)  # (runs, c)
    n_runs = data.shape[0]
    if n_runs < stats.MIN_RUNS:
        return None
    mean = data.mean(axis=0)
    cov = np.atleast_2d(np.cov(data, rowvar=False))
    rng = np.random.default_rng(seed)
    point = _smallest(mean, cov, rng, n_sims)
    redrawn = []
    for _ in range(n_redraws):
        sample = rng.multivariate_normal(mean, cov, size=n_runs, method="svd")
        found = _smallest(
            sample.mean(axis=0), np.atleast_2d(np.cov(sample, rowvar=False)), rng, n_sims
        )
        redrawn.append(np.inf if found is None else found)
    low, high = np.percentile(redrawn, [5, 95], method="nearest")

    def finite(x: float) -> int | None:
        return None if not np.isfinite(x) else int(x)

    return RunsNeeded(point, finite(low), finite(high))
