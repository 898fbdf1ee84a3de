"""Findings: the paper's claims read on synthetic score matrices with a known answer."""

from __future__ import annotations

import numpy as np
import pytest

from cpd.results.claims import CLAIMS, comparable_margin
from cpd.results.findings import (
    INCONCLUSIVE,
    NOT_MEASURED,
    NOT_REPRODUCED,
    REPRODUCED,
    Evidence,
    avg_rows,
    check_findings,
    score_matrices,
    setting_values,
)
from cpd.results.findings_report import findings_markdown

STREAM = ("cube", "rect", "bunny", "cross", "teddy")
SIZES = (10, 100, 1000)
REPLAY = ("ReplayBR", "ReplayRP", "ReplayRPR", "ReplayEX")
TITLES = [
    "Naive forgets",
    "ReplayRP is comparable to Cumulative",
    "ReplayBR is comparable to Cumulative with a large buffer",
    "Every replay strategy deteriorates as M decreases",
    "KL and MSE outperform NLL; KL is the highest (Table I)",
    "ReplayRPR is best at M = 100, where it outperforms ReplayRP",
]


def _matrix(avg_after: list[float]) -> np.ndarray:
    """A score matrix whose Avg after experience i is ``avg_after[i]`` (every cell seen so
    far equal to it; the unseen ones 0)."""
    n = len(avg_after)
    m = np.zeros((n, n))
    for i, value in enumerate(avg_after):
        m[i, : i + 1] = value
    return m


def _paper_like(**avg: float) -> dict[str, list[float]]:
    """Each setting's Avg after each experience; a flat row of its Avg row by default."""
    rows = {
        "Naive": [242, 92, 62, 28, 21],
        "Cumulative": [170] * 5,
        **{
            f"{s}_M{m}": [v] * 5
            for (s, m), v in {
                ("ReplayBR", 1000): 166,
                ("ReplayRP", 1000): 170,
                ("ReplayRPR", 1000): 160,
                ("ReplayEX", 1000): 168,
                ("ReplayBR", 100): 167,
                ("ReplayRP", 100): 168,
                ("ReplayRPR", 100): 180,
                ("ReplayEX", 100): 156,
                ("ReplayBR", 10): 151,
                ("ReplayRP", 10): 162,
                ("ReplayRPR", 10): 143,
                ("ReplayEX", 10): 81,
            }.items()
        },
        **{f"Joint_{loss}": [v] for loss, v in (("mse", 140), ("nll", 105), ("kl", 152))},
    }
    rows.update({name: [v] * len(rows[name]) for name, v in avg.items()})
    return rows


def _evidence(rows, runs=4, noise=2.0, smoke=False, seed=7) -> Evidence:
    """Runs scattered around each row; the scatter is centred, so means are exact."""
    rng = np.random.default_rng(seed)
    matrices = {}
    for name, avg_after in rows.items():
        if name.startswith("Joint"):
            base = np.full((1, len(STREAM)), avg_after[0])
        else:
            base = _matrix(avg_after)
        draw = rng.normal(0, noise, (runs, 1, 1))
        matrices[name] = base + draw - draw.mean()
    return Evidence(matrices, STREAM, SIZES, smoke=smoke, run_minutes={n: 6.0 for n in rows})


def test_the_paper_like_scores_reproduce_every_finding_and_carry_the_papers_words() -> None:
    findings = check_findings(_evidence(_paper_like()))
    assert [f.claim.title for f in findings] == TITLES
    assert [claim(STREAM, SIZES).title for claim in CLAIMS] == TITLES  # one function each
    assert [f.verdict for f in findings] == [REPRODUCED] * 6, [f.reason for f in findings]
    assert "averaged task score gradually decreases" in findings[0].claim.quote


@pytest.mark.parametrize(
    ("index", "change", "verdict"),
    [
        (0, {"Naive": [100, 120, 80, 60, 40]}, NOT_REPRODUCED),  # rises after the rect
        (1, {"ReplayRP_M10": 120}, NOT_REPRODUCED),  # 29% below Cumulative: beyond 10%
        (1, {"ReplayRP_M10": 210}, NOT_REPRODUCED),  # far above is not comparable either
        (2, {"ReplayBR_M100": 150}, NOT_REPRODUCED),  # 12% below: beyond BR's 5.3%
        (3, {"ReplayEX_M10": 170}, NOT_REPRODUCED),
        (4, {"Joint_kl": 130}, NOT_REPRODUCED),  # KL below MSE: "KL the highest" fails
        (5, {"ReplayRPR_M100": 150}, NOT_REPRODUCED),
    ],
)
def test_a_result_against_the_papers_words_is_not_reproduced(index, change, verdict) -> None:
    rows = _paper_like()
    rows.update({k: v if isinstance(v, list) else [v] * len(rows[k]) for k, v in change.items()})
    finding = check_findings(_evidence(rows))[index]
    assert finding.verdict == verdict, finding.reason


def test_noise_wider_than_the_margins_is_inconclusive_with_runs_that_would_decide() -> None:
    evidence = _evidence(_paper_like(), runs=3, noise=15.0)
    findings = check_findings(evidence)
    assert findings[5].verdict == INCONCLUSIVE and "not resolved" in findings[5].reason
    text = findings_markdown(findings, evidence, " (scale: default)")
    assert "To decide it with 80% power" in text and "core-hours" in text


def test_one_run_or_the_smoke_scale_decides_nothing() -> None:
    for evidence, reason in (
        (_evidence(_paper_like(), runs=1), "1 run(s)"),
        (_evidence(_paper_like(), smoke=True), "plumbing only"),
    ):
        for finding in check_findings(evidence):
            assert finding.verdict == INCONCLUSIVE and reason in finding.reason


def test_a_missing_setting_is_not_measured() -> None:
    rows = _paper_like()
    del rows["ReplayRPR_M1000"]
    findings = check_findings(_evidence(rows))
    assert findings[5].verdict == NOT_MEASURED and "ReplayRPR_M1000" in findings[5].reason
    assert findings[3].verdict == REPRODUCED  # needs only M = 10 and 100


def test_the_alternative_reading_is_shown_beside_the_verdict() -> None:
    findings = check_findings(_evidence(_paper_like(ReplayBR_M100=156), noise=0.5))
    # 8.2% below Cumulative: outside BR's own 5.3% margin, inside RP's 10%.
    assert findings[2].verdict == NOT_REPRODUCED
    assert findings[2].alternative[0] == REPRODUCED
    text = findings_markdown(findings, _evidence(_paper_like()))
    assert "Alternative reading:" in text and "> ReplayBR, instead" in text


def test_margins_come_from_the_papers_table() -> None:
    assert comparable_margin("ReplayRP", (10, 100, 1000))[0] == pytest.approx(17 / 170)
    margin, source = comparable_margin("ReplayBR", (100, 1000))
    assert (
        margin == pytest.approx(9 / 170) and "ReplayBR 161 vs Cumulative 170 at M = 100" in source
    )


def test_unequal_episode_counts_and_run_counts_are_clear_errors() -> None:
    runs = [np.zeros((5, 5, 5)), np.zeros((5, 5, 5)), np.zeros((5, 5, 4))]
    with pytest.raises(ValueError, match=r"Naive: .*run 0: 5, run 1: 5, run 2: 4"):
        score_matrices({"Naive": runs})
    with pytest.raises(ValueError, match="different numbers of runs"):
        Evidence({"Naive": np.zeros((3, 5, 5)), "Cumulative": np.zeros((2, 5, 5))}, STREAM, SIZES)


def test_setting_values_are_the_tables_numbers() -> None:
    rng = np.random.default_rng(1)
    episodes = [rng.normal(50, 20, (5, 5, 4)) for _ in range(3)]
    matrices = score_matrices({"Naive": episodes, "Joint_kl": [e[:1] for e in episodes]})
    means = [e.mean(axis=2) for e in episodes]
    table_avg = [np.mean([m[i, : i + 1].mean() for i in range(5)]) for m in means]
    assert avg_rows(matrices["Naive"]) == pytest.approx(table_avg)
    assert setting_values(matrices, "Joint_kl") == pytest.approx([m[0].mean() for m in means])
