"""Intervals and tests over independent runs: the statistics of every table, diff and finding.

The design: ``R`` runs, each a training seed shared by every setting, evaluated
on the same ``K`` starts (``eval.seed``). The quantity a table or a finding
reports is the expected value over training runs *on these evaluation starts*;
with the starts fixed, a run's mean over its episodes is one independent
draw, and every setting (and every difference of settings) is a function of
the same run's values, so comparisons are paired by run. The interval is
Student's t on the ``R`` run-level values with ``R - 1`` degrees of freedom:
exact for normal run values whatever the split of noise between runs, starts
and episodes (docs/design.md, "Intervals and verdicts", has the coverage this
gives in simulation and why not a bootstrap).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import stats

LEVEL = 0.95
"""Two-sided confidence of every interval."""
ALPHA = (1 - LEVEL) / 2
"""One-sided level of every test: a bound of the 95% interval beyond 0."""
MIN_RUNS = 2
"""A t-interval needs two runs to estimate their spread."""


@dataclass(frozen=True)
class Interval:
    """A mean over runs with its 95% t-interval (NaN bounds for a single run)."""

    estimate: float
    low: float
    high: float
    std: float
    n_runs: int

    def shown(self, decimals: int = 0) -> str:
        """``12 [4, 20]``, or the estimate alone when there is no interval."""
        if not np.isfinite(self.low):
            return f"{self.estimate:.{decimals}f}"
        return f"{self.estimate:.{decimals}f} [{self.low:.{decimals}f}, {self.high:.{decimals}f}]"


def t_bounds(values: np.ndarray, level: float = LEVEL) -> tuple[np.ndarray, ...]:
    """Mean, low, high and std of the t-interval along the last axis (runs), vectorised.

    With one run the bounds and std are NaN; with zero spread the bounds are the mean.
    """
    values = np.asarray(values, dtype=np.float64)
    n = values.shape[-1]
    mean = values.mean(axis=-1)
    if n < MIN_RUNS:
        nan = np.full_like(mean, np.nan)
        return mean, nan, nan, nan
    std = values.std(axis=-1, ddof=1)
    half = stats.t.ppf(0.5 + level / 2, n - 1) * std / np.sqrt(n)
    return mean, mean - half, mean + half, std


def interval(values: Sequence[float] | np.ndarray) -> Interval:
    """The 95% t-interval of the mean of run-level ``values``."""
    runs = np.asarray(values, dtype=np.float64).reshape(-1)
    if runs.size == 0:
        raise ValueError("an interval needs at least one run")
    mean, low, high, std = (float(x) for x in t_bounds(runs))
    return Interval(mean, low, high, std, int(runs.size))


def one_sided_p(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided t-test p-values along the last axis: (mean > 0, mean < 0).

    The first is small when the runs show the mean above 0; the second when
    below. NaN with fewer than two runs; a spread of 0 gives 0 or 1 by sign.
    """
    values = np.asarray(values, dtype=np.float64)
    n = values.shape[-1]
    if n < MIN_RUNS:
        nan = np.full(values.shape[:-1], np.nan)
        return nan, nan
    mean = values.mean(axis=-1)
    se = values.std(axis=-1, ddof=1) / np.sqrt(n)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(se > 0, mean / se, np.sign(mean) * np.inf)
    return stats.t.sf(t, n - 1), stats.t.cdf(t, n - 1)


def holm(pvalues: np.ndarray, alpha: float = ALPHA) -> np.ndarray:
    """Holm's step-down rejections along the last axis (family-wise error at most ``alpha``)."""
    p = np.asarray(pvalues, dtype=np.float64)
    m = p.shape[-1]
    order = np.argsort(p, axis=-1)
    ranked = np.take_along_axis(p, order, axis=-1)
    thresholds = alpha / (m - np.arange(m))
    # Reject the k smallest, where k is the first rank whose p misses its threshold.
    passing = np.cumprod(ranked <= thresholds, axis=-1).astype(bool)
    rejected = np.zeros_like(passing)
    np.put_along_axis(rejected, order, passing, axis=-1)
    return rejected
