"""The paper's findings, each checked with an explicit criterion and honest intervals.

A finding is a set of *components*, each a quantity that must be positive for
the paper's claim to hold (e.g. Cumulative's Avg x 0.9 minus ReplayBR's Avg,
sign flipped). Each component is estimated on the per-episode scores of every
run and given a 95% interval by a two-level bootstrap: runs are resampled with
replacement, then episodes within each drawn run. Settings are resampled
together (the same runs and the same episode indices), because runs share
their seeds and every row is evaluated on the same episodes (common random
numbers): a comparison is a paired one.

Verdicts: **reproduced** when every component's interval lies above 0, **not
reproduced** when some component's interval lies below 0, **inconclusive**
otherwise: and always with fewer than :data:`MIN_RUNS` runs, at the smoke
scale, or when the level the claim needs is not there (e.g. a Cumulative
below half the experts' mean rotates too little for "close to Cumulative" to
mean anything). **not measured** when the config lacks a setting.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

REPLAY = ("ReplayBR", "ReplayRP", "ReplayRPR", "ReplayEX")
MIN_RUNS = 3
"""Fewer runs than this decide nothing: three numbers make no interval."""
N_RESAMPLES = 4000
LEVEL = 0.95
REPRODUCED, NOT_REPRODUCED, INCONCLUSIVE, NOT_MEASURED = (
    "reproduced",
    "not reproduced",
    "inconclusive",
    "not measured",
)

Samples = Mapping[str, np.ndarray]
"""Per setting name, a (runs, episodes) array of one quantity (degrees)."""


def avg_row_samples(runs: Sequence[np.ndarray]) -> np.ndarray:
    """The Avg row per (run, episode) from each run's ``episodes[i, j, k]``.

    Avg after experience ``i`` is the mean over the objects seen so far
    (``j <= i``); the Avg row is its mean over experiences. Both are linear, so
    the mean over episodes of these values is the table's Avg row.
    """
    values = []
    for episodes in runs:
        n = episodes.shape[0]
        per_row = [episodes[i, : i + 1].mean(axis=0) for i in range(n)]  # (episodes,) each
        values.append(np.mean(per_row, axis=0))
    return np.asarray(values)


def last_avg_samples(runs: Sequence[np.ndarray]) -> np.ndarray:
    """Avg after the last experience (every object) per (run, episode)."""
    return np.asarray([episodes[-1].mean(axis=0) for episodes in runs])


def bootstrap(
    samples: Samples,
    statistic: Callable[[Mapping[str, float]], float],
    n_resamples: int = N_RESAMPLES,
    seed: int = 0,
) -> tuple[float, float, float]:
    """``statistic`` of the settings' means, and its two-level percentile interval.

    Every setting is resampled with the same run and episode indices (paired).
    Returns (estimate, low, high); with one run and one episode the interval
    is the estimate itself.
    """
    shapes = {np.shape(a) for a in samples.values()}
    if len(shapes) != 1:
        raise ValueError(f"paired settings need equal (runs, episodes) shapes, got {shapes}")
    n_runs, n_episodes = shapes.pop()
    estimate = statistic({name: float(np.mean(a)) for name, a in samples.items()})
    rng = np.random.default_rng(seed)
    runs = rng.integers(n_runs, size=(n_resamples, n_runs))
    episodes = rng.integers(n_episodes, size=(n_resamples, n_runs, n_episodes))
    means = {
        name: np.asarray(a)[runs[..., None], episodes].mean(axis=(1, 2))
        for name, a in samples.items()
    }
    values = np.array(
        [statistic({name: float(m[b]) for name, m in means.items()}) for b in range(n_resamples)]
    )
    tail = (1 - LEVEL) / 2 * 100
    low, high = np.percentile(values, [tail, 100 - tail])
    return estimate, float(low), float(high)


@dataclass(frozen=True)
class Component:
    """One quantity that must be positive for the claim: its estimate and interval."""

    label: str
    estimate: float
    low: float
    high: float

    @property
    def resolved(self) -> bool | None:
        """True above 0, False below 0, None when the interval contains 0."""
        if self.low > 0:
            return True
        if self.high < 0:
            return False
        return None


@dataclass(frozen=True)
class Finding:
    """One claim of the paper and its check."""

    claim: str
    criterion: str
    paper: str
    ours: str
    verdict: str
    reason: str = ""


def _interval(value: tuple[float, float, float]) -> str:
    estimate, low, high = value
    if math.isclose(low, high):
        return f"{estimate:.0f}"
    return f"{estimate:.0f} [{low:.0f}, {high:.0f}]"


@dataclass(frozen=True)
class Evidence:
    """What the findings are checked on."""

    samples: Samples  # per setting (see cpd.results.findings.settings_of), (runs, episodes)
    experts_mean: float  # mean of the experts' scores (degrees)
    n_runs: int
    smoke: bool = False

    def has(self, *names: str) -> bool:
        return all(name in self.samples for name in names)

    def value(self, name: str) -> str:
        return _interval(bootstrap({name: self.samples[name]}, lambda m: m[name]))


def _decide(
    evidence: Evidence, components: Sequence[Component], guard: tuple[bool, str]
) -> tuple[str, str]:
    """The verdict and its reason from the components, the run count and the guard."""
    if evidence.smoke:
        return INCONCLUSIVE, "smoke scale: these results exercise the plumbing only"
    if evidence.n_runs < MIN_RUNS:
        return INCONCLUSIVE, f"{evidence.n_runs} run(s); at least {MIN_RUNS} decide"
    ok, why = guard
    if not ok:
        return INCONCLUSIVE, why
    resolved = [c.resolved for c in components]
    if all(r is True for r in resolved):
        return REPRODUCED, "every interval lies above 0"
    if any(r is False for r in resolved):
        failed = ", ".join(c.label for c in components if c.resolved is False)
        return NOT_REPRODUCED, f"below 0: {failed}"
    open_ = ", ".join(c.label for c in components if c.resolved is None)
    return INCONCLUSIVE, f"intervals contain 0: {open_}"


def _components(
    evidence: Evidence,
    names: Sequence[str],
    parts: Mapping[str, Callable[[Mapping[str, float]], float]],
) -> list[Component]:
    samples = {n: evidence.samples[n] for n in names}
    return [Component(label, *bootstrap(samples, f)) for label, f in parts.items()]


def _shown(components: Sequence[Component]) -> str:
    return "; ".join(f"{c.label}: {_interval((c.estimate, c.low, c.high))}" for c in components)


def _difference(
    a: str, b: str, b_scale: float = 1.0, a_scale: float = 1.0
) -> Callable[[Mapping[str, float]], float]:
    """The statistic ``a_scale * a - b_scale * b`` of two settings' means."""
    return lambda v: a_scale * v[a] - b_scale * v[b]


def _better_of(a: str, b: str, c: str, c_scale: float) -> Callable[[Mapping[str, float]], float]:
    """The statistic ``max(a, b) - c_scale * c``."""
    return lambda v: max(v[a], v[b]) - c_scale * v[c]


def _level_guard(evidence: Evidence, name: str) -> tuple[bool, str]:
    """A reference must rotate the objects: at least half the experts' mean score."""
    level = float(np.mean(evidence.samples[name]))
    half = 0.5 * evidence.experts_mean
    if evidence.experts_mean > 0 and level >= half:
        return True, ""
    return False, f"{name} {level:.0f} is below half the experts' mean ({half:.0f})"


def _not_measured(claim: str, criterion: str, paper: str, missing: str) -> Finding:
    return Finding(claim, criterion, paper, "n/a", NOT_MEASURED, f"the config has no {missing}")


def check_findings(evidence: Evidence) -> list[Finding]:
    """The paper's six findings, checked on ``evidence`` (see the module docstring)."""
    findings = []

    claim = "Naive forgets catastrophically"
    criterion = (
        "after the last experience, Naive's Avg is below half of Cumulative's "
        "(0.5 x Cumulative - Naive > 0); Cumulative at least half the experts' mean"
    )
    paper = "Naive 21, Cumulative 139"
    if evidence.has("Naive_last", "Cumulative_last"):
        parts = {
            "0.5 Cumulative - Naive": _difference("Cumulative_last", "Naive_last", a_scale=0.5)
        }
        components = _components(evidence, ["Naive_last", "Cumulative_last"], parts)
        verdict = _decide(evidence, components, _level_guard(evidence, "Cumulative_last"))
        ours = (
            f"Naive {evidence.value('Naive_last')}, Cumulative "
            f"{evidence.value('Cumulative_last')}; {_shown(components)}"
        )
        findings.append(Finding(claim, criterion, paper, ours, *verdict))
    else:
        findings.append(_not_measured(claim, criterion, paper, "Naive or Cumulative"))

    for m, paper in (("1000", "replay 160-174 vs Cumulative 170"), ("100", "156-170 vs 170")):
        claim = f"Replay is close to Cumulative at M = {m}"
        criterion = (
            "each of the four replay strategies' Avg row is at least 90% of Cumulative's "
            "(replay - 0.9 x Cumulative > 0); Cumulative at least half the experts' mean"
        )
        names = [f"{s}_M{m}" for s in REPLAY]
        if evidence.has(*names, "Cumulative"):
            parts = {
                f"{s} - 0.9 Cumulative": _difference(f"{s}_M{m}", "Cumulative", 0.9) for s in REPLAY
            }
            components = _components(evidence, [*names, "Cumulative"], parts)
            verdict = _decide(evidence, components, _level_guard(evidence, "Cumulative"))
            ours = ", ".join(f"{s} {evidence.value(f'{s}_M{m}')}" for s in REPLAY)
            ours += f"; Cumulative {evidence.value('Cumulative')}; {_shown(components)}"
            findings.append(Finding(claim, criterion, paper, ours, *verdict))
        else:
            findings.append(
                _not_measured(claim, criterion, paper, f"M = {m} for all four replay strategies")
            )

    claim = "Everything degrades at M = 10 and ReplayEX collapses"
    criterion = (
        "every replay Avg at M = 10 is below its M = 100 Avg, ReplayEX is the lowest at "
        "M = 10, and below 60% of Cumulative"
    )
    paper = "M = 10: BR 151, RP 153, RPR 143, EX 81 (Cumulative 170)"
    names = [f"{s}_M{m}" for s in REPLAY for m in ("10", "100")]
    if evidence.has(*names, "Cumulative"):
        parts = {f"{s} M100 - M10": _difference(f"{s}_M100", f"{s}_M10") for s in REPLAY}
        parts |= {
            f"{s} - ReplayEX at M10": _difference(f"{s}_M10", "ReplayEX_M10") for s in REPLAY[:3]
        }
        parts["0.6 Cumulative - ReplayEX M10"] = _difference(
            "Cumulative", "ReplayEX_M10", a_scale=0.6
        )
        components = _components(evidence, [*names, "Cumulative"], parts)
        verdict = _decide(evidence, components, _level_guard(evidence, "Cumulative"))
        ours = ", ".join(f"{s} {evidence.value(f'{s}_M10')}" for s in REPLAY)
        findings.append(
            Finding(claim, criterion, paper, f"M = 10: {ours}; {_shown(components)}", *verdict)
        )
    else:
        findings.append(_not_measured(claim, criterion, paper, "M = 10 and M = 100 for all four"))

    claim = "KL and MSE are about equal and better than NLL (Table I)"
    criterion = "Joint's Avg with KL and MSE within 10% of their mean of each other, NLL below both"
    paper = "MSE 140, NLL 105, KL 142"
    names = ["Joint_kl", "Joint_mse", "Joint_nll"]
    if evidence.has(*names):

        def tolerance(v: Mapping[str, float]) -> float:
            return 0.1 * abs(v["Joint_kl"] + v["Joint_mse"]) / 2

        parts = {
            "10% - (KL - MSE)": lambda v: tolerance(v) - (v["Joint_kl"] - v["Joint_mse"]),
            "10% - (MSE - KL)": lambda v: tolerance(v) - (v["Joint_mse"] - v["Joint_kl"]),
            "KL - NLL": _difference("Joint_kl", "Joint_nll"),
            "MSE - NLL": _difference("Joint_mse", "Joint_nll"),
        }
        components = _components(evidence, names, parts)
        verdict = _decide(evidence, components, _level_guard(evidence, "Joint_kl"))
        ours = ", ".join(f"{n[6:].upper()} {evidence.value(n)}" for n in names)
        findings.append(Finding(claim, criterion, paper, f"{ours}; {_shown(components)}", *verdict))
    else:
        findings.append(_not_measured(claim, criterion, paper, "Joint runs for kl, mse and nll"))

    claim = "Reward-prioritised replay (RP, RPR) is at least as good as balanced replay (BR)"
    criterion = (
        "at every M, the better of RP and RPR reaches at least 95% of BR's Avg "
        "(max(RP, RPR) - 0.95 x BR > 0); BR at least half the experts' mean"
    )
    paper = "M = 1000: BR 162, RP 174, RPR 160; M = 100: 161, 168, 170; M = 10: 151, 153, 143"
    sizes = sorted(
        {n.rsplit("_M", 1)[1] for n in evidence.samples if n.startswith("ReplayBR_M")}, key=int
    )
    sizes = [m for m in sizes if evidence.has(f"ReplayRP_M{m}", f"ReplayRPR_M{m}")]
    if sizes:
        components = []
        guard = (True, "")
        for m in sizes:
            br, rp, rpr = f"ReplayBR_M{m}", f"ReplayRP_M{m}", f"ReplayRPR_M{m}"
            components += _components(
                evidence, [br, rp, rpr], {f"M = {m}": _better_of(rp, rpr, br, 0.95)}
            )
            ok, why = _level_guard(evidence, br)
            if not ok and guard[0]:
                guard = (ok, why)
        verdict = _decide(evidence, components, guard)
        ours = "; ".join(
            f"M = {m}: " + ", ".join(f"{s[6:]} {evidence.value(f'{s}_M{m}')}" for s in REPLAY[:3])
            for m in sizes
        )
        findings.append(
            Finding(
                claim,
                criterion,
                paper,
                f"{ours}; max(RP, RPR) - 0.95 BR: {_shown(components)}",
                *verdict,
            )
        )
    else:
        findings.append(_not_measured(claim, criterion, paper, "ReplayBR, RP and RPR"))
    return findings


def settings_of(
    episodes: Mapping[str, Sequence[np.ndarray]],
) -> dict[str, np.ndarray]:
    """The samples the findings compare, from each setting's runs' ``episodes`` arrays.

    Keys of ``episodes`` are setting names (``ReplayBR_M100``, ``Naive``,
    ``Cumulative``, ``Joint_kl``, ...). Continual settings give their Avg row;
    Naive and Cumulative also their Avg after the last experience (``*_last``);
    Joint's single row gives the mean over objects.
    """
    samples = {}
    for name, runs in episodes.items():
        # Joint's one row has seen every object; the Avg row's "seen so far"
        # would keep only the stream's first.
        joint = name.startswith("Joint")
        samples[name] = last_avg_samples(runs) if joint else avg_row_samples(runs)
        if name in ("Naive", "Cumulative"):
            samples[f"{name}_last"] = last_avg_samples(runs)
    return samples


def runs_needed(samples: Samples, difference_deg: float, n_episodes: int) -> int | None:
    """Runs that resolve an Avg-row difference of ``difference_deg`` (95% half-width).

    From the paired differences of every pair of replay strategies at the same
    M: the between-run variance of their run means and the episode variance
    within runs (one-way random effects, method of moments), averaged over the
    pairs; None when fewer than two runs leave the variances unknown.
    """
    between, within = [], []
    for m in {n.rsplit("_M", 1)[1] for n in samples if "_M" in n}:
        names = [f"{s}_M{m}" for s in REPLAY if f"{s}_M{m}" in samples]
        for i, a in enumerate(names):
            for b in names[i + 1 :]:
                d = np.asarray(samples[a]) - np.asarray(samples[b])
                if d.shape[0] < 2 or d.shape[1] < 2:
                    return None
                w = float(np.mean(np.var(d, axis=1, ddof=1)))
                within.append(w)
                between.append(max(0.0, float(np.var(d.mean(axis=1), ddof=1)) - w / d.shape[1]))
    if not within:
        return None
    variance_one_run = float(np.mean(between)) + float(np.mean(within)) / n_episodes
    return max(MIN_RUNS, math.ceil(variance_one_run * (1.96 / difference_deg) ** 2))


def power_markdown(samples: Samples, n_runs: int, n_episodes: int) -> str:
    """How many runs would resolve 5 and 10 degree differences, at 1x and 2x the episodes."""
    rows = []
    for episodes in (n_episodes, 2 * n_episodes):
        cells = [runs_needed(samples, d, episodes) for d in (5.0, 10.0)]
        if any(c is None for c in cells):
            return "Power: not estimable (needs at least two runs and two episodes)."
        rows.append(f"| {episodes} | {cells[0]} | {cells[1]} |")
    return "\n".join(
        [
            f"Power, from the measured variances of the paired differences between replay "
            f"strategies ({n_runs} runs x {n_episodes} episodes now): runs needed so that a "
            "95% interval of an Avg-row difference is narrower than +/- the difference.",
            "",
            "| episodes per cell | runs for 5 deg | runs for 10 deg |",
            "|---:|---:|---:|",
            *rows,
        ]
    )


def findings_markdown(findings: Sequence[Finding], title_note: str = "", note: str = "") -> str:
    """The findings as a Markdown report: claim, verdict, criterion, both sides' numbers."""
    lines = [f"# The paper's findings, checked{title_note}", ""]
    if note:
        lines += [note, ""]
    lines += [
        "| finding | verdict | criterion | paper | ours (mean [95% CI]; components) |",
        "|---|---|---|---|---|",
    ]
    for f in findings:
        verdict = f"**{f.verdict}**" + (f" ({f.reason})" if f.reason else "")
        lines.append(f"| {f.claim} | {verdict} | {f.criterion} | {f.paper} | {f.ours} |")
    return "\n".join(lines) + "\n"
