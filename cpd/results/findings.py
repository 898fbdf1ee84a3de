"""The paper's findings, each checked against our numbers with an explicit criterion.

Every :class:`Finding` states the paper's claim, the numbers behind it on both
sides (ours with 95% bootstrap intervals over runs) and whether it is
reproduced; ``None`` when the config does not produce the cells it needs
(e.g. no M = 10). The criteria are written into the report, so a reader can
disagree with them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd

REPLAY = ("ReplayBR", "ReplayRP", "ReplayRPR", "ReplayEX")


@dataclass(frozen=True)
class Finding:
    """One claim of the paper and its check."""

    claim: str
    criterion: str
    paper: str
    ours: str
    reproduced: bool | None


class _Cells:
    """Lookup of comparison cells by key; missing cells are None."""

    def __init__(self, comparison: pd.DataFrame) -> None:
        self.rows = {
            (r.table, r.key, r.memory_size, r.experience, r.object): r
            for r in comparison.itertuples()
        }

    def get(self, table: str, key: str, memory_size: str = "", experience: str = "", obj: str = ""):
        return self.rows.get((table, key, memory_size, experience, obj))


def _fmt(cell) -> str:
    if cell is None:
        return "n/a"
    interval = f" [{cell.ci_low:.0f}, {cell.ci_high:.0f}]" if math.isfinite(cell.ci_low) else ""
    return f"{cell.ours:.0f}{interval}"


def _avg(cells: _Cells, strategy: str, memory_size: str):
    return cells.get("cpd", strategy, memory_size, "Avg")


def check_findings(comparison: pd.DataFrame, stream: Sequence[str]) -> list[Finding]:
    """The five findings of the paper, checked on ``comparison`` (see :mod:`cpd.results.paper`)."""
    cells = _Cells(comparison)
    last = stream[-1]
    findings = []

    naive = cells.get("baselines", "Naive", "", last, "Avg")
    cumulative = cells.get("baselines", "Cumulative", "", last, "Avg")
    ok = None
    if naive is not None and cumulative is not None:
        ok = bool(
            cumulative.ours > 0
            and naive.ours < 0.5 * cumulative.ours
            and naive.ci_high < cumulative.ci_low
        )
    findings.append(
        Finding(
            "Naive forgets catastrophically",
            "Cumulative's Avg after the last experience is positive, Naive's is below "
            "half of it, and their 95% intervals do not overlap",
            "Naive 21, Cumulative 139",
            f"Naive {_fmt(naive)}, Cumulative {_fmt(cumulative)}",
            ok,
        )
    )

    for memory_size in ("1000", "100"):
        reference = _avg(cells, "Cumulative", memory_size)
        replay = {s: _avg(cells, s, memory_size) for s in REPLAY}
        present = {s: c for s, c in replay.items() if c is not None}
        ok = None
        if reference is not None and present:
            # A reference that does not rotate the objects makes "close to it" empty.
            ok = reference.ours > 0 and all(
                c.ours >= 0.9 * reference.ours for c in present.values()
            )
        paper = {"1000": "162-174 vs 170", "100": "156-170 vs 170"}[memory_size]
        ours = ", ".join(f"{s} {_fmt(c)}" for s, c in present.items())
        findings.append(
            Finding(
                f"Replay is close to Cumulative at M = {memory_size}",
                "Cumulative's Avg row is positive and every replay strategy's is at least "
                "90% of it",
                f"replay {paper} (Cumulative)",
                f"{ours}; Cumulative {_fmt(reference)}" if present else "n/a",
                ok,
            )
        )

    at_10 = {s: _avg(cells, s, "10") for s in REPLAY}
    at_100 = {s: _avg(cells, s, "100") for s in REPLAY}
    reference = _avg(cells, "Cumulative", "10")
    ok = None
    if all(c is not None for c in (*at_10.values(), *at_100.values(), reference)):
        degraded = all(at_10[s].ours < at_100[s].ours for s in REPLAY)
        collapse = min(REPLAY, key=lambda s: at_10[s].ours) == "ReplayEX"
        ok = bool(degraded and collapse and at_10["ReplayEX"].ours < 0.6 * reference.ours)
    findings.append(
        Finding(
            "Everything degrades at M = 10 and ReplayEX collapses",
            "at M = 10 every replay Avg is below its M = 100 Avg, and ReplayEX is the "
            "lowest, below 60% of Cumulative",
            "M = 10: BR 151, RP 153, RPR 143, EX 81 (Cumulative 170)",
            ", ".join(f"{s} {_fmt(c)}" for s, c in at_10.items()),
            ok,
        )
    )

    losses = {loss: cells.get("loss", loss, "", "", "Avg") for loss in ("mse", "nll", "kl")}
    ok = None
    if all(c is not None for c in losses.values()):
        kl, mse, nll = losses["kl"].ours, losses["mse"].ours, losses["nll"].ours
        ok = bool(abs(kl - mse) <= 0.1 * max(abs(kl), abs(mse)) and nll < min(kl, mse))
    findings.append(
        Finding(
            "KL and MSE are about equal and better than NLL (Table I)",
            "KL and MSE Avg within 10% of each other, NLL below both",
            "MSE 140, NLL 105, KL 142",
            ", ".join(f"{loss.upper()} {_fmt(c)}" for loss, c in losses.items()),
            ok,
        )
    )

    sizes = sorted({r.memory_size for r in cells.rows.values() if r.table == "cpd"}, key=int)
    pairs = {m: [_avg(cells, s, m) for s in ("ReplayBR", "ReplayRP", "ReplayRPR")] for m in sizes}
    measured = {m: p for m, p in pairs.items() if all(c is not None for c in p)}
    ok = None
    if measured:
        ok = all(max(rp.ours, rpr.ours) >= br.ours for br, rp, rpr in measured.values())
    findings.append(
        Finding(
            "Reward-prioritised replay (RP, RPR) is at least as good as balanced replay (BR)",
            "at every M, the better of RP and RPR has an Avg at least BR's",
            "M = 1000: BR 162, RP 174, RPR 160; M = 100: 161, 168, 170; M = 10: 151, 153, 143",
            "; ".join(
                f"M = {m}: BR {_fmt(br)}, RP {_fmt(rp)}, RPR {_fmt(rpr)}"
                for m, (br, rp, rpr) in measured.items()
            )
            or "n/a",
            ok,
        )
    )
    return findings


def findings_markdown(findings: Sequence[Finding], note: str = "") -> str:
    """The findings as a Markdown report: claim, verdict, criterion, both sides' numbers."""
    verdicts = {True: "reproduced", False: "not reproduced", None: "not measured"}
    lines = ["# The paper's findings, checked", ""]
    if note:
        lines += [note, ""]
    lines += [
        "| finding | verdict | criterion | paper | ours (mean [95% CI]) |",
        "|---|---|---|---|---|",
    ]
    for f in findings:
        lines.append(
            f"| {f.claim} | **{verdicts[f.reproduced]}** | {f.criterion} | {f.paper} | {f.ours} |"
        )
    return "\n".join(lines) + "\n"
