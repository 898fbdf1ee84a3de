"""The experts at a glance: scores at both physics beside the paper's level, and their cost.

One row per object: the selected seed, its evaluation score at the config's
physics and at the reference physics (the paper's experts are at the latter),
the in-hand score at the reference physics (min(score, upright) per episode: yaw a
tumble cannot earn), the
score at the paper's substep (0.0002 s; the reference physics is 0.0004 s), the
paper's level (its single-expert student, ``cpd.results.paper.paper_expert_level``)
and the training wall time of every candidate seed, so a user can tell weak
teachers from a continual-learning effect and see what the experts cost.
"""

from __future__ import annotations

import csv
import json
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd


@dataclass(frozen=True)
class ExpertRow:
    """One object's selected expert; scores in degrees (mean and std over episodes)."""

    object: str
    recipe: str  # how its experts were trained (cpd.config.recipe_label)
    seed: int
    steps: int
    score: float
    score_std: float
    score_reference: float
    score_reference_std: float
    in_hand_reference: float  # mean of min(score, upright) per episode
    score_paper_physics: float  # at the paper's substep, 0.0002 s
    paper: float
    reference_over_paper: float
    wall_min: float  # the selected seed's training, minutes (its last attempt)
    wall_min_all_seeds: float


def expert_row(
    object_name: str,
    selection: str | os.PathLike[str],
    scores: str | os.PathLike[str],
    metas: Sequence[str | os.PathLike[str]],
    timings: Sequence[str | os.PathLike[str]],
    paper: float,
    recipe: str = "",
) -> ExpertRow:
    """Read one object's ``selected.json``, ``scores.csv`` and every seed's ``meta.json``
    and ``timing.json`` (in the same seed order)."""
    chosen = json.loads(Path(selection).read_text())["seed"]
    with open(scores, newline="") as handle:
        rows = list(csv.DictReader(handle))
    if not rows:
        raise ValueError(f"{scores}: no evaluation episode")
    train = np.array([float(r["score"]) for r in rows])
    reference = np.array([float(r["score_reference"]) for r in rows])
    in_hand = np.array([float(r["in_hand_score_reference"]) for r in rows])
    paper_physics = np.array([float(r["score_paper_physics"]) for r in rows])
    results = [json.loads(Path(path).read_text())["result"] for path in metas]
    walls = [float(json.loads(Path(path).read_text())["wall_s"]) for path in timings]
    by_seed = {int(r["seed"]): r for r in results}
    wall_by_seed = dict(zip(by_seed, walls, strict=True))
    if chosen not in by_seed:
        raise ValueError(f"{object_name}: selected seed {chosen} has no meta.json among {metas}")
    return ExpertRow(
        object=object_name,
        recipe=recipe,
        seed=chosen,
        steps=int(by_seed[chosen]["total_timesteps"]),
        score=float(train.mean()),
        score_std=float(train.std()),
        score_reference=float(reference.mean()),
        score_reference_std=float(reference.std()),
        in_hand_reference=float(in_hand.mean()),
        score_paper_physics=float(paper_physics.mean()),
        paper=paper,
        reference_over_paper=float(reference.mean() / paper) if paper else float("nan"),
        wall_min=wall_by_seed[chosen] / 60,
        wall_min_all_seeds=sum(walls) / 60,
    )


#: The experts table's page headers (degrees, minutes); the CSV keeps the field names.
HEADERS = {
    "object": "object",
    "recipe": "recipe",
    "seed": "seed",
    "steps": "PPO steps",
    "score": "training physics",
    "score_std": "std, training",
    "score_reference": "reference physics (0.0004 s)",
    "score_reference_std": "std, reference",
    "in_hand_reference": "in hand, reference",
    "score_paper_physics": "paper physics (0.0002 s)",
    "paper": "paper's single-expert student",
    "reference_over_paper": "reference / paper",
    "wall_min": "training, min",
    "wall_min_all_seeds": "all seeds, min",
}


def readable(table: pd.DataFrame) -> pd.DataFrame:
    """The table with the page's headers: scores in degrees, times in minutes."""
    return table.rename(columns=HEADERS)


def experts_table(rows: Sequence[ExpertRow]) -> pd.DataFrame:
    """The rows as a table, in the order given (the stream's)."""
    return pd.DataFrame([asdict(row) for row in rows])
