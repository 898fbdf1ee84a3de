"""Continual distillation of expert PPO policies into one student.

``student`` builds and saves the PPO student, ``losses`` holds the distillation losses,
``strategies`` the memory strategies (what to train on as experiences arrive) and
``trainer`` the supervised loop that ties them together. ``settings`` says which
config keys a run depends on; it imports no torch, so the workflow's rule files can
read it while Snakemake parses them, and this package imports its submodules lazily.
"""

from __future__ import annotations

import importlib
from typing import Any

_EXPORTS = {
    "LOSSES": "losses",
    "ExpertTargets": "losses",
    "get_loss": "losses",
    "STRATEGIES": "strategies",
    "MemoryGroup": "strategies",
    "Strategy": "strategies",
    "TrainingData": "strategies",
    "Transitions": "strategies",
    "concatenate_experiences": "strategies",
    "make_strategy": "strategies",
    "make_student": "student",
    "policy_gaussian": "student",
    "save_student": "student",
    "EpochLog": "trainer",
    "distill": "trainer",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_EXPORTS[name]}"), name)
