"""The paper's findings, each checked on the paper's own words with run-level t statistics.

A finding is a set of *components*: per run, a quantity that must be positive
for the paper's sentence to hold (e.g. ReplayRPR's Avg row at M = 100 minus
ReplayRP's). Each is a function of one run's score matrices, and runs share
their seeds across settings, so every comparison is paired by run; the
evaluation starts are the same in every run and setting (cpd.results.stats).

Verdicts (one-sided tests at :data:`~cpd.results.stats.ALPHA`, i.e. a bound of
the 95% t-interval beyond 0):

- **reproduced**: every component's interval lies above 0 (an intersection-union
  test: its false rate is at most 2.5% without a correction);
- **not reproduced**: some component lies below 0 after Holm's correction over
  the finding's components (family-wise 2.5%);
- **inconclusive** otherwise, with fewer than two runs, or at the smoke scale;
- **not measured** when the config lacks a setting.

"Comparable" claims are equivalence tests (two one-sided tests) with a margin
taken from the paper's own Table III and cited beside the criterion. Where a
reading of the paper's sentence needs a choice, the finding also shows the
verdict under the alternative reading.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from cpd.results import stats
from cpd.results.paper import load_paper
from cpd.results.tables import avg_after_experience, forgetting

REPLAY = ("ReplayBR", "ReplayRP", "ReplayRPR", "ReplayEX")
"""The replay strategies the paper's sentences name, in its Table III's column order."""
REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE, NOT_MEASURED = (
    "reproduced",
    "not reproduced",
    "inconclusive",
    "not measured",
)

Runs = Mapping[str, np.ndarray]
"""Per setting name (``Naive``, ``Cumulative``, ``ReplayBR_M100``, ``Joint_kl``), each
run's score matrix (mean over its evaluation episodes), shape (runs, experiences, objects)."""

Parts = Callable[[Runs], dict[str, np.ndarray]]
"""Component label -> per-run values (shape (runs,)) that must be positive."""


def score_matrices(episodes: Mapping[str, Sequence[np.ndarray]]) -> dict[str, np.ndarray]:
    """Each setting's runs' score matrices from their ``episodes[i, j, k]`` arrays.

    Every run of a setting must have the same number of evaluation episodes
    (the same starts); a mismatch is an error naming the runs.
    """
    matrices = {}
    for name, runs in episodes.items():
        counts = [np.shape(run)[-1] for run in runs]
        if len(set(counts)) > 1:
            shown = ", ".join(f"run {i}: {c}" for i, c in enumerate(counts))
            raise ValueError(
                f"{name}: runs were evaluated on different numbers of episodes ({shown}); "
                "rerun them with the same eval.episodes"
            )
        matrices[name] = np.asarray([np.asarray(run).mean(axis=-1) for run in runs])
    return matrices


def avg_rows(matrices: np.ndarray) -> np.ndarray:
    """Per run, the table's Avg row (mean over experiences of the Avg after each)."""
    return np.asarray([avg_after_experience(m).mean() for m in matrices])


def setting_values(runs: Runs, name: str) -> np.ndarray:
    """Per run, the number a setting shows in the paper's tables: Joint's mean over its
    one row (every object seen), otherwise the Avg row."""
    matrices = runs[name]
    if name.startswith("Joint"):
        return matrices[:, -1].mean(axis=-1)
    return avg_rows(matrices)


@dataclass(frozen=True)
class Component:
    """One per-run quantity that must be positive for the claim, with its test."""

    label: str
    values: np.ndarray  # (runs,)

    @property
    def interval(self) -> stats.Interval:
        return stats.interval(self.values)

    @property
    def p_values(self) -> tuple[float, float]:
        """One-sided p of (above 0, below 0)."""
        above, below = stats.one_sided_p(self.values)
        return float(above), float(below)

    def shown(self) -> str:
        return f"{self.label}: {self.interval.shown()}"


def resolve(values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The verdict rule, vectorised over (..., components, runs) arrays: whether each
    set of components reads (reproduced, not reproduced)."""
    above, below = stats.one_sided_p(values)
    reproduced = np.all(above < stats.ALPHA, axis=-1)
    return reproduced, ~reproduced & stats.holm(below).any(axis=-1)


def decide(components: Sequence[Component]) -> tuple[str, str]:
    """The verdict and its reason (module docstring), from the components alone."""
    values = np.stack([c.values for c in components])
    reproduced, not_reproduced = resolve(values)
    if reproduced:
        return REPRODUCED, "every interval lies above 0"
    above, below = stats.one_sided_p(values)
    if not_reproduced:
        against = stats.holm(below)
        failed = ", ".join(c.label for c, bad in zip(components, against, strict=True) if bad)
        return NOT_REPRODUCED, f"below 0 after Holm's correction: {failed}"
    open_ = ", ".join(c.label for c, p in zip(components, above, strict=True) if p >= stats.ALPHA)
    return INCONCLUSIVE, f"not resolved: {open_}"


@dataclass(frozen=True)
class Reading:
    """A criterion in words and the components that test it."""

    criterion: str
    parts: Parts


@dataclass(frozen=True)
class Claim:
    """One of the paper's findings: its sentence, its numbers and how we read it."""

    title: str
    quote: str
    paper: str
    settings: Callable[[Sequence[int]], tuple[str, ...]]  # from the config's memory sizes
    reading: Reading
    alternative: Reading | None = None


@dataclass(frozen=True)
class Finding:
    """A claim checked: the verdict, its reason and the components behind it."""

    claim: Claim
    verdict: str
    reason: str = ""
    components: tuple[Component, ...] = ()
    alternative: tuple[str, str] | None = None  # (verdict, reason) under the alternative
    ours: str = ""
    settings: tuple[str, ...] = ()  # the settings compared


@dataclass(frozen=True)
class Evidence:
    """What the findings are checked on."""

    runs: Runs
    stream: tuple[str, ...]
    memory_sizes: tuple[int, ...]
    smoke: bool = False
    run_minutes: Mapping[str, float] = field(default_factory=dict)
    """Core-minutes of one run of each setting (for the cost of more runs)."""

    def __post_init__(self) -> None:
        counts = {name: len(v) for name, v in self.runs.items()}
        if len(set(counts.values())) > 1:
            raise ValueError(f"settings have different numbers of runs {counts}; runs pair them")

    @property
    def n_runs(self) -> int:
        return min((len(v) for v in self.runs.values()), default=0)

    def value(self, name: str) -> str:
        return stats.interval(setting_values(self.runs, name)).shown()


# --- the paper's numbers --------------------------------------------------------------------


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


def claims(stream: Sequence[str], memory_sizes: Sequence[int]) -> tuple[Claim, ...]:
    """The paper's five findings, read for this stream and these memory sizes."""
    large = tuple(m for m in memory_sizes if m >= 100)  # "larger than 10%" of 1000 episodes
    rp_margin, rp_source = comparable_margin("ReplayRP", (10, 100, 1000))
    br_margin, br_source = comparable_margin("ReplayBR", (100, 1000))
    naive_after = ", ".join(f"{v:.0f}" for v in PAPER_NAIVE_AFTER)

    def paper_row(*names: str) -> str:
        shown = (n.replace("Replay", "").replace("_M", " M").replace("Joint_", "") for n in names)
        return ", ".join(f"{s} {PAPER[n]:.0f}" for s, n in zip(shown, names, strict=True))

    return (
        Claim(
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
        ),
        Claim(
            "ReplayRP is comparable to Cumulative",
            "ReplayRP exhibits comparable performance to the upper bound cumulative strategy.",
            paper_row(*(f"ReplayRP_M{m}" for m in (1000, 100, 10)), "Cumulative"),
            lambda sizes: (*_replay_names(sizes, ("ReplayRP",)), "Cumulative"),
            Reading(
                f"at every M, ReplayRP's Avg row within +/- {rp_margin:.1%} of Cumulative's "
                f"(two one-sided tests; margin {rp_source})",
                lambda runs: _equivalent(runs, "ReplayRP", memory_sizes, rp_margin),
            ),
        ),
        Claim(
            "ReplayBR is comparable to Cumulative with a large buffer",
            "ReplayBR, instead, demonstrates comparable performance when a sufficiently large "
            "replay buffer size is provided (preferably larger than 10% of the length of a "
            "single experience).",
            paper_row(*(f"ReplayBR_M{m}" for m in (1000, 100)), "Cumulative"),
            lambda sizes: (
                *_replay_names([m for m in sizes if m >= 100], ("ReplayBR",)),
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
        ),
        Claim(
            "Every replay strategy deteriorates as M decreases",
            "Notably, the performance of all replay strategies deteriorates as the replay "
            "buffer size decreases. [...] as the replay buffer size decreases, ReplayEX is "
            "unable to fully capitalize on the data diversity, leading to a decline in "
            "performance.",
            "; ".join(paper_row(*(f"{s}_M{m}" for m in (1000, 100, 10))) for s in REPLAY),
            lambda sizes: _replay_names((10, 100)),
            Reading(
                "each replay strategy's Avg row at M = 100 is above its M = 10 one (the "
                "paper's own table is not monotone from 1000 to 100: RPR 160 < 170)",
                lambda runs: {
                    f"{s.removeprefix('Replay')} M100 - M10": _difference(
                        runs, f"{s}_M100", f"{s}_M10"
                    )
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
        ),
        Claim(
            "KL and MSE outperform NLL; KL is the highest (Table I)",
            "Training with the KL and MSE learning criteria outperforms training with the NLL "
            "criterion. Specifically, the KL achieves the highest performance.",
            paper_row("Joint_kl", "Joint_mse", "Joint_nll").upper(),
            lambda sizes: ("Joint_kl", "Joint_mse", "Joint_nll"),
            Reading(
                "Joint training's Avg: KL - NLL > 0, MSE - NLL > 0 and KL - MSE > 0",
                lambda runs: {
                    "KL - NLL": _difference(runs, "Joint_kl", "Joint_nll"),
                    "MSE - NLL": _difference(runs, "Joint_mse", "Joint_nll"),
                    "KL - MSE": _difference(runs, "Joint_kl", "Joint_mse"),
                },
            ),
        ),
        Claim(
            "ReplayRPR is best at M = 100, where it outperforms ReplayRP",
            "ReplayRPR achieves its best performance when the buffer size is M=10^2. In this "
            "scenario, ReplayRPR outperforms ReplayRP by incorporating randomness during "
            "reward-prioritized sampling.",
            paper_row(*(f"ReplayRPR_M{m}" for m in (1000, 100, 10)), "ReplayRP_M100"),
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
        ),
    )


def _components(reading: Reading, runs: Runs) -> tuple[Component, ...]:
    return tuple(Component(label, v) for label, v in reading.parts(runs).items())


def check(claim: Claim, evidence: Evidence) -> Finding:
    """One claim's verdict on ``evidence`` (module docstring)."""
    names = claim.settings(evidence.memory_sizes)
    missing = [n for n in names if n not in evidence.runs]
    if missing:
        return Finding(claim, NOT_MEASURED, f"the config has no {', '.join(missing)}")
    components = _components(claim.reading, evidence.runs)
    ours = "; ".join(f"{n} {evidence.value(n)}" for n in names)
    if evidence.smoke:
        verdict = (INCONCLUSIVE, "smoke scale: these results exercise the plumbing only")
    elif evidence.n_runs < stats.MIN_RUNS:
        verdict = (INCONCLUSIVE, f"{evidence.n_runs} run(s); a t-interval needs {stats.MIN_RUNS}")
    else:
        verdict = decide(components)
    alternative = None
    if claim.alternative is not None and not evidence.smoke and evidence.n_runs >= stats.MIN_RUNS:
        alternative = decide(_components(claim.alternative, evidence.runs))
    return Finding(claim, *verdict, components, alternative, ours, names)


def check_findings(evidence: Evidence) -> list[Finding]:
    """Every claim of :func:`claims` checked on ``evidence``."""
    return [check(c, evidence) for c in claims(evidence.stream, evidence.memory_sizes)]
