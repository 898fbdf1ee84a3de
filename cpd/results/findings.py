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
from cpd.results.tables import avg_after_experience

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
    """Every claim of :func:`cpd.results.claims.claims` checked on ``evidence``."""
    from cpd.results.claims import claims  # the claims are built of this module's types

    return [check(c, evidence) for c in claims(evidence.stream, evidence.memory_sizes)]
