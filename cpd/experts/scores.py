"""The selected expert's per-episode scores, measured as students are evaluated.

Each expert is scored on its own object with the evaluation seed of every run
(``cpd.seeds.expert_evaluation_seed``), at the config's physics and at the
reference physics; the tables' expert row reads these files.
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from cpd.config import PhysicsConfig
from cpd.sim.evaluate import (
    EpisodeStats,
    episode_seeds,
    evaluate_policy,
)
from cpd.store.inputs import load_model
from cpd.store.rows import format_score, write_rows

EXPERT_SCORE_COLUMNS = (
    "object",
    "episode",
    "reset_seed",
    "return",
    "score",
    "length",
    "return_reference",
    "score_reference",
    "upright_score",
    "upright_score_reference",
    "score_paper_physics",
    "upright_score_paper_physics",
    "in_hand_score",
    "in_hand_score_reference",
)
"""Columns of an expert's ``scores.csv``: one row per evaluation episode, scores in degrees;
``*_reference``: the same episode at the reference physics (:meth:`PhysicsConfig.reference`,
substep 0.0004 s); ``*_paper_physics``: at the paper's substep, 0.0002 s
(:meth:`PhysicsConfig.paper_physics`);
``upright_*``: the yaw earned while the object stayed upright (``cpd.sim.reward``), which a
tumble cannot earn; ``in_hand_*``: min(score, upright score), the episode's yaw earned held
upright, never more than it turned (``EpisodeStats.in_hand_scores``). The paper's tables use
``score``, selection the in-hand score of episodes of its own."""


def evaluate_expert(
    model_path: str | os.PathLike[str],
    object_name: str,
    episodes: int,
    seed: int,
    physics: PhysicsConfig,
) -> EpisodeStats:
    """An expert's deterministic rollouts on its own object, as students are evaluated."""
    model = load_model(model_path, producer="select_expert")
    return evaluate_policy(model, object_name, physics, episodes, seed)


def write_expert_scores(
    path: str | os.PathLike[str],
    object_name: str,
    stats: EpisodeStats,
    reference: EpisodeStats,
    seed: int,
    paper: EpisodeStats,
) -> None:
    """Per-episode expert results as CSV (``EXPERT_SCORE_COLUMNS``), written atomically.

    ``stats`` at the config's physics, ``reference`` and ``paper`` the same reset
    seeds at the reference and the paper's physics.
    """
    n_episodes = int(stats.scores.shape[0])
    for name, other in (("reference", reference), ("paper physics", paper)):
        if other.scores.shape[0] != n_episodes:
            raise ValueError(
                f"{object_name}: {other.scores.shape[0]} {name} episodes, {n_episodes} others"
            )
    reset_seeds = episode_seeds(seed, n_episodes)
    rows = [
        {
            "object": object_name,
            "episode": k,
            "reset_seed": reset_seeds[k],
            "return": format_score(stats.returns[k]),
            "score": format_score(stats.scores[k]),
            "length": int(stats.lengths[k]),
            "return_reference": format_score(reference.returns[k]),
            "score_reference": format_score(reference.scores[k]),
            "upright_score": format_score(stats.upright_scores[k]),
            "upright_score_reference": format_score(reference.upright_scores[k]),
            "score_paper_physics": format_score(paper.scores[k]),
            "upright_score_paper_physics": format_score(paper.upright_scores[k]),
            "in_hand_score": format_score(stats.in_hand_scores[k]),
            "in_hand_score_reference": format_score(reference.in_hand_scores[k]),
        }
        for k in range(n_episodes)
    ]
    write_rows(Path(path), EXPERT_SCORE_COLUMNS, rows)


def read_expert_score(path: str | os.PathLike[str], column: str = "score") -> float:
    """Mean of ``column`` (one of ``EXPERT_SCORE_COLUMNS``' scores, degrees) in a ``scores.csv``."""
    with open(path, newline="") as handle:
        scores = [float(row[column]) for row in csv.DictReader(handle)]
    if not scores:
        raise ValueError(f"{path}: no evaluation episode")
    return float(np.mean(scores))


def read_expert_scores(
    stream: Sequence[str], paths: Sequence[str | os.PathLike[str]], column: str = "score"
) -> dict[str, float]:
    """The experts' mean scores (degrees) by object; ``paths`` in stream order."""
    return {name: read_expert_score(path, column) for name, path in zip(stream, paths, strict=True)}
