"""Selecting an object's expert among its seeds: the best evaluation return wins."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from stable_baselines3 import PPO

from cpd.store.provenance import sha256_file


@dataclass(frozen=True)
class Candidate:
    """One trained seed of an object's expert, as seen by selection."""

    seed: int
    best_step: int
    best_return: float
    best_score: float  # degrees
    final_return: float
    final_score: float  # degrees
    model_sha256: str


@dataclass(frozen=True)
class Selection:
    """The chosen expert of one object and every candidate's figures."""

    object_name: str
    seed: int
    candidates: list[Candidate]

    def to_dict(self) -> dict[str, Any]:
        return {
            "object": self.object_name,
            "seed": self.seed,
            "candidates": [asdict(c) for c in self.candidates],
        }


def select_expert(
    object_name: str, metas: Mapping[int, Path], models: Mapping[int, Path]
) -> Selection:
    """Pick the seed with the best evaluation return (lowest seed among ties).

    ``metas`` and ``models`` map each seed to its ``meta.json`` and ``best_model.zip``.
    """
    candidates = []
    for seed in sorted(metas):
        result = json.loads(Path(metas[seed]).read_text())["result"]
        candidates.append(
            Candidate(
                seed=seed,
                best_step=int(result["best_step"]),
                best_return=float(result["best_return"]),
                best_score=float(result["best_score"]),
                final_return=float(result["final_return"]),
                final_score=float(result["final_score"]),
                model_sha256=sha256_file(models[seed]),
            )
        )
    if not candidates:
        raise ValueError(f"select_expert: no candidate seeds for {object_name!r}")
    chosen = max(candidates, key=lambda c: (c.best_return, -c.seed))
    return Selection(object_name=object_name, seed=chosen.seed, candidates=candidates)


def load_expert(path: Path) -> PPO:
    """A trained expert, for sampling demonstrations or evaluation (CPU, no environment)."""
    return PPO.load(path, device="cpu")
