"""findings.md: each of the paper's findings with its sentence, our criterion, the verdict,
the runs behind it and, where it is inconclusive, the runs (and core-hours) that would decide it."""

from __future__ import annotations

from collections.abc import Sequence

from cpd.results.findings import INCONCLUSIVE, Evidence, Finding
from cpd.results.power import runs_needed
from cpd.results.stats import LEVEL


def _section(number: int, finding: Finding, evidence: Evidence) -> list[str]:
    claim = finding.claim
    verdict = f"**{finding.verdict}**" + (f" ({finding.reason})" if finding.reason else "")
    lines = [
        f"## {number}. {claim.title}: {verdict}",
        "",
        f"> {claim.quote}",
        "",
        f"- Paper: {claim.paper}.",
        f"- Criterion: {claim.reading.criterion}.",
    ]
    if finding.ours:
        runs = f"{evidence.n_runs} run" + ("s" if evidence.n_runs != 1 else "")
        lines.append(f"- Ours ({runs}, Avg rows): {finding.ours}.")
    if finding.components:
        shown = "; ".join(c.shown() for c in finding.components)
        lines.append(f"- Components (mean [{LEVEL:.0%} t-interval over runs]): {shown}.")
    if claim.alternative is not None:
        alt = (
            "not checked"
            if finding.alternative is None
            else "**{}** ({})".format(*finding.alternative)
        )
        lines.append(f"- Alternative reading: {claim.alternative.criterion}: {alt}.")
    if finding.verdict == INCONCLUSIVE and finding.components:
        needed = runs_needed([c.values for c in finding.components])
        if needed is not None:
            minutes = [evidence.run_minutes.get(n) for n in finding.settings]
            cost = (
                f"; at {needed.point} runs, {needed.point * sum(minutes) / 60:.1f} core-hours "
                "for the settings it compares"
                if needed.point is not None and minutes and None not in minutes
                else ""
            )
            lines.append(
                f"- To decide it with 80% power (simulated from the measured components): "
                f"{needed.shown()} runs{cost}."
            )
    return [*lines, ""]


def findings_markdown(
    findings: Sequence[Finding], evidence: Evidence, heading: str = "", note: str = ""
) -> str:
    """The findings page: a summary table, then one section per finding."""
    lines = [f"# The paper's findings, checked{heading}", ""]
    if note:
        lines += [note, ""]
    lines += ["| finding | verdict | alternative reading |", "|---|---|---|"]
    for f in findings:
        alt = "" if f.alternative is None else f.alternative[0]
        lines.append(f"| {f.claim.title} | {f.verdict} | {alt} |")
    lines.append("")
    for number, finding in enumerate(findings, start=1):
        lines += _section(number, finding, evidence)
    return "\n".join(lines)
