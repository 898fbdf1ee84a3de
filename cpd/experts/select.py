"""Selecting an object's expert: its seeds' best checkpoints re-scored on fresh starts.

A training ranks its checkpoints on a few episodes of its own, so its "best" is
partly the luck of those episodes (the maximum of noisy means is biased up).
Selection re-scores every seed's top-k checkpoints on one set of selection
episodes (``cpd.seeds.selection_seed``), never the experts' evaluation episodes
(the tables' reference row) nor the demonstrations' starts, and keeps the
highest mean in-hand score: min(score, upright score) per episode, so a tumble
or a turn back while tilted does not win it. Ties go to the lower seed, then
the earlier step.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO

from cpd.config import PhysicsConfig
from cpd.experts.top import load_model_bytes, read_archive
from cpd.seeds import expert_evaluation_seed, selection_seed
from cpd.sim.evaluate import episode_seeds, evaluate_policy
from cpd.store.provenance import sha256_bytes

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Candidate:
    """One kept checkpoint of one seed, with its training and selection figures."""

    seed: int
    steps: int
    training_return: float
    training_score: float  # degrees, on the training's own evaluation episodes
    score: float  # degrees: the selection episodes' mean paper score
    upright_score: float  # degrees
    in_hand_score: float  # degrees: mean of min(score, upright), what selection ranks
    model_sha256: str


@dataclass(frozen=True)
class Selection:
    """The chosen expert of one object, every candidate's figures and the episodes behind them."""

    object_name: str
    seed: int
    steps: int
    episodes: int
    candidates: list[Candidate]

    def to_dict(self) -> dict[str, Any]:
        return {
            "object": self.object_name,
            "seed": self.seed,
            "steps": self.steps,
            "episodes": self.episodes,
            "candidates": [asdict(c) for c in self.candidates],
        }

    @property
    def chosen(self) -> Candidate:
        return next(c for c in self.candidates if (c.seed, c.steps) == (self.seed, self.steps))


def chosen_sha256(selection: Mapping[str, Any]) -> str:
    """The chosen model's sha256, from a ``selected.json``'s contents."""
    key = (selection["seed"], selection["steps"])
    found = [c for c in selection["candidates"] if (c["seed"], c["steps"]) == key]
    return str(found[0]["model_sha256"])


def choose(candidates: list[Candidate]) -> Candidate:
    """The highest mean in-hand score; the lower seed, then the earlier step, among ties."""
    if not candidates:
        raise ValueError("select_expert: no candidate checkpoints")
    return max(candidates, key=lambda c: (c.in_hand_score, -c.seed, -c.steps))


def check_starts_apart(
    eval_seed: int, episodes: int, evaluation_episodes: int, demo_starts: range
) -> None:
    """Refuse selection starts that coincide with the experts' evaluation or demonstration
    starts: an expert chosen on the episodes it is then scored on would be scored too high."""
    chosen = set(episode_seeds(selection_seed(eval_seed), episodes))
    evaluation = set(episode_seeds(expert_evaluation_seed(eval_seed), evaluation_episodes))
    shared = chosen & (evaluation | set(demo_starts))
    if shared:
        raise ValueError(f"selection starts {sorted(shared)} are also evaluation or demo starts")


def select_expert(
    object_name: str,
    tops: Mapping[int, Path],
    physics: PhysicsConfig,
    episodes: int,
    eval_seed: int,
) -> tuple[Selection, bytes]:
    """Re-score each seed's kept checkpoints (``tops``: seed -> ``top_models.zip``) and pick one.

    Returns the selection and the chosen model's bytes.
    """
    seed_of_episodes = selection_seed(eval_seed)
    candidates, models = [], {}
    for seed in sorted(tops):
        for kept, data in read_archive(Path(tops[seed])):
            stats = evaluate_policy(
                load_model_bytes(data), object_name, physics, episodes, seed_of_episodes
            )
            candidates.append(
                Candidate(
                    seed=seed,
                    steps=kept.steps,
                    training_return=kept.training_return,
                    training_score=kept.training_score,
                    score=stats.mean_score,
                    upright_score=float(np.mean(stats.upright_scores)),
                    in_hand_score=float(np.mean(stats.in_hand_scores)),
                    model_sha256=sha256_bytes(data),
                )
            )
            models[seed, kept.steps] = data
            log.info(
                "%s seed %d step %d: in hand %.1f deg (score %.1f, upright %.1f; training %.1f)",
                object_name,
                seed,
                kept.steps,
                candidates[-1].in_hand_score,
                candidates[-1].score,
                candidates[-1].upright_score,
                kept.training_score,
            )
    chosen = choose(candidates)
    log.info("chosen: seed %d step %d of %d candidates", chosen.seed, chosen.steps, len(candidates))
    selection = Selection(object_name, chosen.seed, chosen.steps, episodes, candidates)
    return selection, models[chosen.seed, chosen.steps]


def load_expert(path: Path) -> PPO:
    """A trained expert, for sampling demonstrations or evaluation (CPU, no environment)."""
    return PPO.load(path, device="cpu")
