"""Findings: three verdicts from two-level bootstrap intervals, on synthetic score sets."""

from __future__ import annotations

import numpy as np
import pytest

from cpd.results.findings import (
    INCONCLUSIVE,
    NOT_MEASURED,
    NOT_REPRODUCED,
    REPRODUCED,
    Evidence,
    avg_row_samples,
    bootstrap,
    check_findings,
    findings_markdown,
    power_markdown,
    settings_of,
)

EXPERTS_MEAN = 150.0
CLAIMS = [
    "Naive forgets catastrophically",
    "Replay is close to Cumulative at M = 1000",
    "Replay is close to Cumulative at M = 100",
    "Everything degrades at M = 10 and ReplayEX collapses",
    "KL and MSE are about equal and better than NLL (Table I)",
    "Reward-prioritised replay (RP, RPR) is at least as good as balanced replay (BR)",
]
REPLAY = ("ReplayBR", "ReplayRP", "ReplayRPR", "ReplayEX")


def _replay(m: int, br: float, rp: float, rpr: float, ex: float) -> dict[str, float]:
    return dict(zip([f"{s}_M{m}" for s in REPLAY], (br, rp, rpr, ex), strict=True))


# Per finding: the settings' mean Avg rows (degrees) for each regime. "wide": the
# paper's ordering by a wide margin; "hair": every margin 0; "reversed": against it.
REGIMES = {
    0: {
        "wide": {"Naive_last": 21, "Cumulative_last": 139},
        "hair": {"Naive_last": 69.5, "Cumulative_last": 139},
        "reversed": {"Naive_last": 139, "Cumulative_last": 139},
    },
    1: {
        "wide": {**_replay(1000, 170, 174, 168, 172), "Cumulative": 170},
        "hair": {**_replay(1000, 153, 153, 153, 153), "Cumulative": 170},
        "reversed": {**_replay(1000, 170, 174, 168, 100), "Cumulative": 170},
    },
    2: {
        "wide": {**_replay(100, 170, 168, 170, 166), "Cumulative": 170},
        "hair": {**_replay(100, 153, 153, 153, 153), "Cumulative": 170},
        "reversed": {**_replay(100, 120, 168, 170, 166), "Cumulative": 170},
    },
    3: {
        "wide": {
            **_replay(10, 151, 153, 143, 81),
            **_replay(100, 161, 168, 170, 156),
            "Cumulative": 170,
        },
        "hair": {
            **_replay(10, 102, 102, 102, 102),
            **_replay(100, 102, 102, 102, 102),
            "Cumulative": 170,
        },
        "reversed": {
            **_replay(10, 170, 170, 170, 81),
            **_replay(100, 161, 168, 170, 156),
            "Cumulative": 170,
        },
    },
    4: {
        "wide": {"Joint_mse": 140, "Joint_nll": 105, "Joint_kl": 142},
        "hair": {"Joint_mse": 140, "Joint_nll": 140, "Joint_kl": 140},
        "reversed": {"Joint_mse": 100, "Joint_nll": 90, "Joint_kl": 160},
    },
    5: {
        "wide": {"ReplayBR_M100": 150, "ReplayRP_M100": 170, "ReplayRPR_M100": 168},
        "hair": {"ReplayBR_M100": 160, "ReplayRP_M100": 152, "ReplayRPR_M100": 150},
        "reversed": {"ReplayBR_M100": 170, "ReplayRP_M100": 120, "ReplayRPR_M100": 125},
    },
}


def _evidence(means, runs=3, episodes=5, shared=4.0, own=4.0, **kwargs) -> Evidence:
    """Per-episode samples whose mean is exactly ``means``: noise shared by every setting
    (the common random numbers of shared episodes) plus each setting's own."""
    rng = np.random.default_rng(7)

    def noise(std: float) -> np.ndarray:
        draw = rng.normal(0, std, (runs, episodes))
        return draw - draw.mean()

    common = noise(shared)
    samples = {name: mean + common + noise(own) for name, mean in means.items()}
    return Evidence(samples, EXPERTS_MEAN, runs, **kwargs)


@pytest.mark.parametrize("finding", range(6))
@pytest.mark.parametrize(
    ("regime", "verdict"),
    [("wide", REPRODUCED), ("hair", INCONCLUSIVE), ("reversed", NOT_REPRODUCED)],
)
def test_each_finding_is_decided_only_when_the_intervals_resolve_it(finding, regime, verdict):
    own = 12.0 if regime == "hair" else 2.0
    results = check_findings(_evidence(REGIMES[finding][regime], own=own))
    assert results[finding].claim == CLAIMS[finding]
    assert results[finding].verdict == verdict, results[finding]


@pytest.mark.parametrize("finding", range(6))
def test_one_run_or_the_smoke_scale_decides_nothing(finding: int) -> None:
    wide = REGIMES[finding]["wide"]
    one_run = check_findings(_evidence(wide, runs=1))[finding]
    assert one_run.verdict == INCONCLUSIVE and "1 run(s)" in one_run.reason
    smoke = check_findings(_evidence(wide, smoke=True))[finding]
    assert smoke.verdict == INCONCLUSIVE and "plumbing only" in smoke.reason


def test_a_reference_that_barely_rotates_guards_the_finding() -> None:
    means = {**_replay(100, 40, 40, 40, 40), "Cumulative": 40}  # below half of 150
    result = check_findings(_evidence(means))[2]
    assert result.verdict == INCONCLUSIVE and "below half the experts' mean" in result.reason


def test_all_four_replay_strategies_are_needed() -> None:
    means = dict(REGIMES[2]["wide"])
    del means["ReplayEX_M100"]
    assert check_findings(_evidence(means))[2].verdict == NOT_MEASURED


def test_two_level_bootstrap_widens_with_episode_noise_and_pairs_settings() -> None:
    rng = np.random.default_rng(0)
    quiet = {"a": 100 + rng.normal(0, 1, (3, 5))}
    noisy = {"a": 100 + rng.normal(0, 30, (3, 5))}
    _, low_q, high_q = bootstrap(quiet, lambda v: v["a"])
    _, low_n, high_n = bootstrap(noisy, lambda v: v["a"])
    assert high_n - low_n > 5 * (high_q - low_q)
    shared = rng.normal(0, 30, (3, 5))
    paired = {"a": 100 + shared, "b": 98 + shared}  # the same episodes: their noise cancels
    estimate, low, high = bootstrap(paired, lambda v: v["a"] - v["b"])
    assert estimate == pytest.approx(2) and low == pytest.approx(2) and high == pytest.approx(2)


def test_avg_row_per_episode_matches_the_tables_avg_row() -> None:
    rng = np.random.default_rng(1)
    runs = [rng.normal(50, 20, (5, 5, 4)) for _ in range(3)]  # experiences x objects x episodes
    samples = avg_row_samples(runs)
    assert samples.shape == (3, 4)
    means = [r.mean(axis=2) for r in runs]
    table_avg = [np.mean([m[i, : i + 1].mean() for i in range(5)]) for m in means]
    assert samples.mean(axis=1) == pytest.approx(table_avg)
    assert {"Naive", "Naive_last"} <= set(settings_of({"Naive": runs}))


def test_joints_sample_is_its_one_rows_mean_over_every_object() -> None:
    rng = np.random.default_rng(2)
    runs = [rng.normal(50, 20, (1, 5, 4)) for _ in range(3)]  # one row: every object seen
    samples = settings_of({"Joint_kl": runs})["Joint_kl"]
    assert samples.shape == (3, 4)
    assert samples == pytest.approx(np.asarray([r[0].mean(axis=0) for r in runs]))
    assert samples != pytest.approx(np.asarray([r[0, 0] for r in runs]))  # not the first object


def test_markdown_states_verdicts_reasons_and_power() -> None:
    means = {**REGIMES[2]["wide"], **_replay(100, 170, 168, 170, 166)}
    evidence = _evidence(means)
    text = findings_markdown(check_findings(evidence), " (scale: default)", "note")
    assert text.startswith("# The paper's findings, checked (scale: default)")
    assert "**reproduced** (every interval lies above 0)" in text and "**not measured**" in text
    power = power_markdown(evidence.samples, 3, 5)
    assert "| 5 |" in power and "| 10 |" in power
    assert "not estimable" in power_markdown(_evidence(means, runs=1).samples, 1, 5)
