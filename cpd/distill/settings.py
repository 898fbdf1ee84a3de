"""Which distill settings a run depends on: importable without torch or PyBullet, since the
workflow's rule files read it while Snakemake parses them (every dry run, every cluster job)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

MEMORYLESS_STRATEGIES = ("Naive", "Cumulative", "Joint")
"""Strategies that keep no replay memory, so do not depend on the memory size M."""

PRIORITISED_STRATEGIES = ("ReplayRP", "ReplayRPR")
"""Strategies that rank episodes by ``distill.priority``; the others ignore it."""


def relevant_distill_settings(strategy: str, section: Mapping[str, Any]) -> dict[str, Any]:
    """The keys of the ``distill`` config section that a run of ``strategy`` depends on.

    ``loss`` is dropped (a run's loss is chosen per run; the section's is the default of the
    tables) and so is ``priority`` except for ``PRIORITISED_STRATEGIES``. Passed as rule
    params, this reruns exactly the runs a change affects.
    """
    dropped = {"loss"} if strategy in PRIORITISED_STRATEGIES else {"loss", "priority"}
    return {key: value for key, value in section.items() if key not in dropped}
