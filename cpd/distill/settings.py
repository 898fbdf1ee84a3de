"""Which strategies exist and which distill settings a run depends on, from the strategy
classes' traits (cpd.distill.strategies). Importable without torch or PyBullet: the
workflow's rule files read it while Snakemake parses them (every dry run, every cluster
job)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from cpd.distill.strategies import STRATEGIES

MEMORYLESS_STRATEGIES = tuple(n for n, c in STRATEGIES.items() if not c.keeps_memory)
"""Strategies that keep no replay memory, so do not depend on the memory size M."""

PRIORITISED_STRATEGIES = tuple(n for n, c in STRATEGIES.items() if c.ranks_episodes)
"""Strategies that rank episodes by ``distill.priority``; the others ignore it."""

REPLAY_STRATEGIES = tuple(n for n, c in STRATEGIES.items() if c.keeps_memory)
"""Strategies whose runs live under ``M{M}`` (rule distill_replay)."""

BASELINE_STRATEGIES = tuple(n for n, c in STRATEGIES.items() if c.baseline)
"""The bounds of the paper's Table II."""

STREAM_WITHOUT_M = tuple(n for n in MEMORYLESS_STRATEGIES if n != "Joint")
"""Continual strategies whose runs do not depend on M, so live at paths without it and are
computed once for every M (rule distill_baseline): the bounds, and those that keep
parameters or nothing instead of episodes (LwF)."""

FIRST_SHARED_STRATEGIES = tuple(n for n, c in STRATEGIES.items() if c.shares_first_experience)
"""Strategies whose runs start from the first experience computed once per (loss, run)
(rule distill_first): it is the same training and evaluation for each of them."""

FIRST_STRATEGY = "Naive"
"""What the shared first experience is computed as: every sharing strategy trains alike."""

PAPER_REPLAY = tuple(n for n in REPLAY_STRATEGIES if STRATEGIES[n].in_paper)
"""The replay strategies the paper's findings speak of."""


def relevant_distill_settings(strategy: str, section: Mapping[str, Any]) -> dict[str, Any]:
    """The keys of the ``distill`` config section that a run of ``strategy`` depends on.

    ``loss`` is dropped (a run's loss is chosen per run; the section's is the default of the
    tables) and so is ``priority`` except for ``PRIORITISED_STRATEGIES``. Passed as rule
    params, this reruns exactly the runs a change affects.
    """
    dropped = {"loss"} if strategy in PRIORITISED_STRATEGIES else {"loss", "priority"}
    return {key: value for key, value in section.items() if key not in dropped}
