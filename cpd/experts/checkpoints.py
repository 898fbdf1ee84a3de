"""A training's resumable state: evaluations so far, random states, checkpoints on disk.

A checkpoint is written after every PPO update; ``latest.json`` names the newest
complete one, and a fingerprint (settings, code, environment) keeps a changed job
from resuming another's work.
"""

from __future__ import annotations

import csv
import json
import logging
import pickle
import random
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from cpd.store.models import save_model
from cpd.store.provenance import atomic_path, write_json

log = logging.getLogger(__name__)

EVALUATION_COLUMNS = ("steps", "return", "score", "return_std", "score_std")
"""Columns of ``evaluations.csv``: the learning curve (``score`` in degrees)."""


@dataclass(frozen=True)
class Evaluation:
    """One point of the learning curve: mean deterministic return and score at ``steps``."""

    steps: int
    mean_return: float
    mean_score: float  # degrees
    return_std: float
    score_std: float

    def row(self) -> dict[str, float]:
        return dict(
            zip(
                EVALUATION_COLUMNS,
                (self.steps, self.mean_return, self.mean_score, self.return_std, self.score_std),
                strict=True,
            )
        )


@dataclass
class TrainingState:
    """Everything beyond the model zip that a resumed training needs."""

    fingerprint: str
    num_timesteps: int
    evaluations: list[Evaluation] = field(default_factory=list)
    rng: dict[str, Any] = field(default_factory=dict)

    @property
    def best(self) -> Evaluation | None:
        """The evaluation with the highest mean return (the earliest among ties)."""
        top = ranked(self.evaluations, 1)
        return top[0] if top else None


def ranked(evaluations: Sequence[Evaluation], k: int) -> list[Evaluation]:
    """The ``k`` evaluations with the highest mean return, best first (earlier among ties)."""
    return sorted(evaluations, key=lambda e: (-e.mean_return, e.steps))[:k]


def capture_rng(env: DummyVecEnv) -> dict[str, Any]:
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        # Checkpoints follow the reset that began each env's current episode;
        # the resumed job draws that episode's start again and replays its actions.
        "envs": [e.unwrapped.reset_rng_state for e in env.envs],
        "episode_actions": [e.unwrapped.episode_actions for e in env.envs],
    }


def restore_rng(env: DummyVecEnv, rng: Mapping[str, Any]) -> None:
    random.setstate(rng["python"])
    np.random.set_state(rng["numpy"])
    torch.set_rng_state(rng["torch"])
    for e, state in zip(env.envs, rng["envs"], strict=True):
        generator = np.random.Generator(np.random.PCG64())
        generator.bit_generator.state = state
        e.unwrapped.np_random = generator


def replay_episodes(env: DummyVecEnv, rng: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """Bring every env back to where its checkpoint found it; the observations and episode starts.

    Called after :func:`restore_rng`: each env resets from its restored state and
    steps its episode's actions again (through its wrappers, so Monitor's episode
    sums are rebuilt). A rollout that ended mid-episode (an object that left the
    hand, ``n_steps`` not a multiple of the episode) then resumes exactly; what
    comes back is what PPO's next rollout starts from (``_last_obs``,
    ``_last_episode_starts``).
    """
    observations, starts = [], []
    for e, actions in zip(env.envs, rng["episode_actions"], strict=True):
        observation, _ = e.reset()
        for action in actions:
            observation, _, terminated, truncated, _ = e.step(action)
            if terminated or truncated:
                raise RuntimeError(
                    "a replayed episode ended before its checkpoint: not deterministic"
                )
        observations.append(observation)
        starts.append(len(actions) == 0)
    return np.stack(observations), np.array(starts)


class Checkpoints:
    """A directory of training checkpoints, one subdirectory per PPO update.

    ``latest.json`` names the newest complete checkpoint and is replaced
    atomically, so a job killed while saving still finds the previous one.
    A checkpoint whose fingerprint (hash of the settings, code and environment)
    differs from the current job's is ignored: changed settings must not resume old work.
    """

    def __init__(self, directory: Path, fingerprint: str) -> None:
        self.directory = Path(directory)
        self.fingerprint = fingerprint

    @property
    def _pointer(self) -> Path:
        return self.directory / "latest.json"

    def latest(self) -> tuple[Path, TrainingState] | None:
        """The newest checkpoint directory and its state, or None if there is none usable."""
        if not self._pointer.is_file():
            return None
        pointer = json.loads(self._pointer.read_text())
        step_dir = self.directory / pointer["checkpoint"]
        # Compared before unpickling: state written by other code may not load.
        if pointer.get("fingerprint") != self.fingerprint:
            log.warning("ignoring checkpoint %s: made with other settings or code", step_dir)
            return None
        with open(step_dir / "state.pkl", "rb") as handle:
            state: TrainingState = pickle.load(handle)
        return step_dir, state

    def save(self, model: PPO, state: TrainingState, top_dir: Path | None) -> Path:
        """Write model, state and the best models so far (``top_dir``) as the newest checkpoint."""
        step_dir = self.directory / f"step{state.num_timesteps:012d}"
        partial = self.directory / f".{step_dir.name}.partial"
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        save_model(model, partial / "model.zip")
        if top_dir is not None and top_dir.is_dir():
            shutil.copytree(top_dir, partial / "top")
        with open(partial / "state.pkl", "wb") as handle:
            pickle.dump(state, handle)
        shutil.rmtree(step_dir, ignore_errors=True)
        partial.rename(step_dir)
        pointer = {
            "checkpoint": step_dir.name,
            "steps": state.num_timesteps,
            "fingerprint": state.fingerprint,
        }
        write_json(self._pointer, pointer)
        for old in self.directory.glob("step*"):
            if old != step_dir:
                shutil.rmtree(old)
        return step_dir

    def remove(self) -> None:
        shutil.rmtree(self.directory, ignore_errors=True)


def write_evaluations(path: Path, evaluations: Sequence[Evaluation]) -> None:
    """The learning curve as CSV (:data:`EVALUATION_COLUMNS`), written atomically."""
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=EVALUATION_COLUMNS)
        writer.writeheader()
        writer.writerows(e.row() for e in evaluations)


def read_evaluations(path: Path) -> list[Evaluation]:
    """Read a learning curve written by :func:`write_evaluations`."""
    with open(path, newline="") as handle:
        return [
            Evaluation(
                int(row["steps"]),
                float(row["return"]),
                float(row["score"]),
                float(row["return_std"]),
                float(row["score_std"]),
            )
            for row in csv.DictReader(handle)
        ]
