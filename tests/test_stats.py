"""The intervals cover what they claim and the verdicts err no more than they promise,
on synthetic scores with a known truth under the design's three noise structures."""

from __future__ import annotations

import numpy as np
import pytest

from cpd.results import coverage, stats


@pytest.mark.parametrize("structure", list(coverage.STRUCTURES))
@pytest.mark.parametrize("n_runs", [3, 5, 10])
def test_the_95_percent_interval_covers_95_percent(structure: str, n_runs: int) -> None:
    cell, difference = coverage.coverage(coverage.STRUCTURES[structure], n_runs)
    assert 0.93 <= cell <= 0.97 and 0.93 <= difference <= 0.97, (cell, difference)


@pytest.mark.parametrize("structure", list(coverage.STRUCTURES))
@pytest.mark.parametrize("n_runs", [3, 10])
def test_false_verdicts_at_the_boundary_stay_below_5_percent(structure: str, n_runs: int) -> None:
    noise = coverage.STRUCTURES[structure]
    _, false_against = coverage.boundary_rates(noise, n_runs, n_components=4)
    false_for, _ = coverage.boundary_rates(noise, n_runs, n_components=4, clear=3)
    assert false_for <= 0.05 and false_against <= 0.05, (false_for, false_against)


def test_t_interval_matches_the_textbook_and_one_run_has_none() -> None:
    result = stats.interval([93.0, 105.0, 117.0])
    half = 4.302652729749464 * 12.0 / np.sqrt(3)  # t(0.975, 2) x sd / sqrt(n)
    assert (result.low, result.high) == pytest.approx((105 - half, 105 + half))
    assert result.shown() == "105 [75, 135]"
    single = stats.interval([42.0])
    assert single.estimate == 42.0 and np.isnan(single.low) and single.shown() == "42"


def test_holm_rejects_step_down() -> None:
    assert stats.holm(np.array([0.001, 0.02, 0.3]), alpha=0.05).tolist() == [True, True, False]
    assert stats.holm(np.array([0.03, 0.02, 0.04]), alpha=0.05).tolist() == [False] * 3
