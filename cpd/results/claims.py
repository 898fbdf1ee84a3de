"""The paper's findings as claims: each a function of the stream and the memory sizes
that returns one :class:`~cpd.results.findings.Claim` (the paper's sentence, its numbers,
the settings it needs, and how its words read as components); :data:`CLAIMS` lists them
in the paper's order. The verdicts are cpd.results.findings'.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from cpd.results.findings import REPLAY, Claim, Reading, Runs, setting_values
from cpd.results.paper import load_paper
from cpd.results.tables import avg_after_experience, forgetting

LARGE_M = 100
"""The paper's "larger than 10% of the length of a single experience" (of 1000 episodes)."""


def _paper_avg() -> tuple[dict[str, float], tuple[float, ...]]:
    """The paper's Avg cells by setting name (``ReplayRP_M100``, ``Joint_kl``, ``Naive``),
    and Naive's Avg after each experience (Table II)."""
    cells, naive_after = {}, []
    for row in load_paper().itertuples():
        if row.table == "cpd" and row.experience == "Avg":
            plain = row.key in ("Naive", "Cumulative")
            cells[row.key if plain else f"{row.key}_M{row.memory_size}"] = row.paper
        elif row.table == "loss" and row.object == "Avg":
            cells[f"Joint_{row.key}"] = row.paper
        elif row.table == "baselines" and row.key == "Naive" and row.object == "Avg":
            naive_after.append(row.paper)
    return cells, tuple(naive_after)


PAPER, PAPER_NAIVE_AFTER = _paper_avg()


def comparable_margin(strategy: str, sizes: Sequence[int]) -> tuple[float, str]:
    """The widest |strategy - Cumulative| gap, as a fraction of Cumulative, that the paper's
    Table III shows in cells its text calls comparable; and where it comes from."""
    gaps = {m: abs(PAPER[f"{strategy}_M{m}"] - PAPER["Cumulative"]) for m in sizes}
    m = max(gaps, key=gaps.get)
    margin = gaps[m] / PAPER["Cumulative"]
    source = (
        f"{margin:.1%} of Cumulative: Table III's widest gap among these cells, "
        f"{strategy} {PAPER[f'{strategy}_M{m}']:.0f} vs Cumulative {PAPER['Cumulative']:.0f} "
        f"at M = {m}"
    )
    return margin, source


# --- the claims -----------------------------------------------------------------------------


def _declines(runs: Runs, stream: Sequence[str]) -> dict[str, np.ndarray]:
    after = np.asarray([avg_after_experience(m) for m in runs["Naive"]])
    return {
        f"after {stream[i]} - after {stream[i + 1]}": after[:, i] - after[:, i + 1]
        for i in range(after.shape[1] - 1)
    }


def _forgetting(runs: Runs) -> dict[str, np.ndarray]:
    return {"Naive forgetting": np.asarray([forgetting(m).mean() for m in runs["Naive"]])}


def _equivalent(runs: Runs, strategy: str, sizes: Sequence[int], margin: float) -> dict:
    """Two one-sided components per M: within ``margin`` x Cumulative on each side."""
    cumulative = setting_values(runs, "Cumulative")
    parts = {}
    for m in sizes:
        ours = setting_values(runs, f"{strategy}_M{m}")
        short = strategy.removeprefix("Replay")
        parts[f"{short} M{m} - (1 - {margin:.3f}) Cum"] = ours - (1 - margin) * cumulative
        parts[f"(1 + {margin:.3f}) Cum - {short} M{m}"] = (1 + margin) * cumulative - ours
    return parts


def _difference(runs: Runs, a: str, b: str) -> np.ndarray:
    return setting_values(runs, a) - setting_values(runs, b)


def _replay_names(sizes: Sequence[int], strategies: Sequence[str] = REPLAY) -> tuple[str, ...]:
    return tuple(f"{s}_M{m}" for s in strategies for m in sizes)


def _paper_row(*names: str) -> str:
    """The paper's Avg cells of ``names``, labelled short (``RP M100 160``)."""
    shown = (n.replace("Replay", "").replace("_M", " M").replace("Joint_", "") for n in names)
    return ", ".join(f"{s} {PAPER[n]:.0f}" for s, n in zip(shown, names, strict=True))


def naive_forgets(stream: Sequence[str], memory_sizes: Sequence[int]) -> Claim:
    """Finding 1: Naive's Avg declines as experiences arrive (Table II), or its forgetting."""
    naive_after = ", ".join(f"{v:.0f}" for v in PAPER_NAIVE_AFTER)
    return Claim(
        "Naive forgets",
        "For Naive Incremental Learning, [...] as the experiences progress, the averaged "
        "task score gradually decreases, indicating that the agent's performance in "
        "previously learned tasks diminishes as it learns new tasks.",
        f"Naive's Avg after each experience: {naive_after} (Table II)",
        lambda sizes: ("Naive",),
        Reading(
            "Naive's Avg over the objects seen so far is lower after each experience than "
            "after the one before (every consecutive decline > 0)",
            lambda runs: _declines(runs, stream),
        ),
        Reading(
            "Naive's forgetting (Chaudhry et al. 2018: each earlier object's best score "
            "before the last experience minus its final score, averaged) > 0",
            _forgetting,
        ),
    )


def rp_comparable(stream: Sequence[str], memory_sizes: Sequence[int]) -> Claim:
    """Finding 2a: ReplayRP within the paper's own margin of Cumulative at every M."""
    rp_margin, rp_source = comparable_margin("ReplayRP", (10, 100, 1000))
    return Claim(
        "ReplayRP is comparable to Cumulative",
        "ReplayRP exhibits comparable performance to the upper bound cumulative strategy.",
        _paper_row(*(f"ReplayRP_M{m}" for m in (1000, 100, 10)), "Cumulative"),
        lambda sizes: (*_replay_names(sizes, ("ReplayRP",)), "Cumulative"),
        Reading(
            f"at every M, ReplayRP's Avg row within +/- {rp_margin:.1%} of Cumulative's "
            f"(two one-sided tests; margin {rp_source})",
            lambda runs: _equivalent(runs, "ReplayRP", memory_sizes, rp_margin),
        ),
    )


def br_comparable(stream: Sequence[str], memory_sizes: Sequence[int]) -> Claim:
    """Finding 2b: ReplayBR within its margin of Cumulative when M >= 100."""
    large = tuple(m for m in memory_sizes if m >= LARGE_M)
    br_margin, br_source = comparable_margin("ReplayBR", (100, 1000))
    rp_margin, _ = comparable_margin("ReplayRP", (10, 100, 1000))
    return Claim(
        "ReplayBR is comparable to Cumulative with a large buffer",
        "ReplayBR, instead, demonstrates comparable performance when a sufficiently large "
        "replay buffer size is provided (preferably larger than 10% of the length of a "
        "single experience).",
        _paper_row(*(f"ReplayBR_M{m}" for m in (1000, 100)), "Cumulative"),
        lambda sizes: (
            *_replay_names([m for m in sizes if m >= LARGE_M], ("ReplayBR",)),
            "Cumulative",
        ),
        Reading(
            f"at every M >= 100, ReplayBR's Avg row within +/- {br_margin:.1%} of "
            f"Cumulative's (two one-sided tests; margin {br_source})",
            lambda runs: _equivalent(runs, "ReplayBR", large, br_margin),
        ),
        Reading(
            f"the same with ReplayRP's margin, +/- {rp_margin:.1%} (the widest gap the "
            "paper calls comparable anywhere)",
            lambda runs: _equivalent(runs, "ReplayBR", large, rp_margin),
        ),
    )


def replay_deteriorates(stream: Sequence[str], memory_sizes: Sequence[int]) -> Claim:
    """Finding 3: every replay strategy loses Avg as M shrinks."""
    return Claim(
        "Every replay strategy deteriorates as M decreases",
        "Notably, the performance of all replay strategies deteriorates as the replay "
        "buffer size decreases. [...] as the replay buffer size decreases, ReplayEX is "
        "unable to fully capitalize on the data diversity, leading to a decline in "
        "performance.",
        "; ".join(_paper_row(*(f"{s}_M{m}" for m in (1000, 100, 10))) for s in REPLAY),
        lambda sizes: _replay_names((10, 100)),
        Reading(
            "each replay strategy's Avg row at M = 100 is above its M = 10 one (the "
            "paper's own table is not monotone from 1000 to 100: RPR 160 < 170)",
            lambda runs: {
                f"{s.removeprefix('Replay')} M100 - M10": _difference(runs, f"{s}_M100", f"{s}_M10")
                for s in REPLAY
            },
        ),
        Reading(
            "monotone at every step: M = 1000 above M = 100 above M = 10 (a reading the "
            "paper's own Table III fails for RPR and BR)",
            lambda runs: {
                f"{s.removeprefix('Replay')} M{a} - M{b}": _difference(
                    runs, f"{s}_M{a}", f"{s}_M{b}"
                )
                for s in REPLAY
                for a, b in ((1000, 100), (100, 10))
                if f"{s}_M1000" in runs
            },
        ),
    )


def kl_highest(stream: Sequence[str], memory_sizes: Sequence[int]) -> Claim:
    """Finding 4: KL and MSE above NLL under Joint training, KL the highest (Table I)."""
    return Claim(
        "KL and MSE outperform NLL; KL is the highest (Table I)",
        "Training with the KL and MSE learning criteria outperforms training with the NLL "
        "criterion. Specifically, the KL achieves the highest performance.",
        _paper_row("Joint_kl", "Joint_mse", "Joint_nll").upper(),
        lambda sizes: ("Joint_kl", "Joint_mse", "Joint_nll"),
        Reading(
            "Joint training's Avg: KL - NLL > 0, MSE - NLL > 0 and KL - MSE > 0",
            lambda runs: {
                "KL - NLL": _difference(runs, "Joint_kl", "Joint_nll"),
                "MSE - NLL": _difference(runs, "Joint_mse", "Joint_nll"),
                "KL - MSE": _difference(runs, "Joint_kl", "Joint_mse"),
            },
        ),
    )


def rpr_best(stream: Sequence[str], memory_sizes: Sequence[int]) -> Claim:
    """Finding 5: ReplayRPR at its best at M = 100, and above ReplayRP there."""
    return Claim(
        "ReplayRPR is best at M = 100, where it outperforms ReplayRP",
        "ReplayRPR achieves its best performance when the buffer size is M=10^2. In this "
        "scenario, ReplayRPR outperforms ReplayRP by incorporating randomness during "
        "reward-prioritized sampling.",
        _paper_row(*(f"ReplayRPR_M{m}" for m in (1000, 100, 10)), "ReplayRP_M100"),
        lambda sizes: (*_replay_names((10, 100, 1000), ("ReplayRPR",)), "ReplayRP_M100"),
        Reading(
            "ReplayRPR's Avg row at M = 100 above its M = 1000 and M = 10 rows, and above "
            "ReplayRP's at M = 100",
            lambda runs: {
                "RPR M100 - M1000": _difference(runs, "ReplayRPR_M100", "ReplayRPR_M1000"),
                "RPR M100 - M10": _difference(runs, "ReplayRPR_M100", "ReplayRPR_M10"),
                "RPR - RP at M100": _difference(runs, "ReplayRPR_M100", "ReplayRP_M100"),
            },
        ),
    )


CLAIMS = (naive_forgets, rp_comparable, br_comparable, replay_deteriorates, kl_highest, rpr_best)
"""The paper's findings, in its order."""


def claims(stream: Sequence[str], memory_sizes: Sequence[int]) -> tuple[Claim, ...]:
    """The paper's findings, read for this stream and these memory sizes."""
    return tuple(claim(stream, memory_sizes) for claim in CLAIMS)
