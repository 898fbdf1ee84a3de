"""A training's k best models by its own evaluations, kept for selection to re-score.

A training evaluation is few episodes on the training's own starts, so the step
it ranks first is partly luck; selection (``cpd.experts.select``) re-scores the
k best on fresh starts instead of trusting it. During training the k models sit
in a directory (``step{N}.zip``), checkpointed with the rest; the job's output is
one zip of them with their ranking, byte for byte the same for the same training.
"""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from cpd.experts.checkpoints import Evaluation, ranked
from cpd.store.models import ZIP_EPOCH, save_model
from cpd.store.provenance import atomic_path

RANKING = "ranking.json"


def member_name(steps: int) -> str:
    return f"step{steps:012d}.zip"


@dataclass(frozen=True)
class TopModel:
    """One kept model: its training step and what the training's evaluation measured."""

    steps: int
    training_return: float
    training_score: float  # degrees


class TopModels:
    """The directory of the ``k`` best models so far of one training."""

    def __init__(self, directory: Path, k: int) -> None:
        self.directory = Path(directory)
        self.k = k

    def path(self, steps: int) -> Path:
        return self.directory / member_name(steps)

    def offer(self, model: Any, evaluation: Evaluation, evaluations: Sequence[Evaluation]) -> None:
        """Keep ``model`` if ``evaluation`` (the newest of ``evaluations``) ranks in the top k,
        and drop the model it pushed out."""
        kept = {e.steps for e in ranked(evaluations, self.k)}
        if evaluation.steps not in kept:
            return
        self.directory.mkdir(parents=True, exist_ok=True)
        save_model(model, self.path(evaluation.steps))
        for stale in self.directory.glob("step*.zip"):
            if int(stale.stem.removeprefix("step")) not in kept:
                stale.unlink()

    def restore(self, saved: Path) -> None:
        """Replace the live directory by a checkpoint's copy (``saved``) of it."""
        shutil.rmtree(self.directory, ignore_errors=True)
        if saved.is_dir():
            shutil.copytree(saved, self.directory)

    def write_archive(self, path: Path, evaluations: Sequence[Evaluation]) -> list[TopModel]:
        """One zip of the kept models, best first, and ``ranking.json``; fixed member dates."""
        top = [TopModel(e.steps, e.mean_return, e.mean_score) for e in ranked(evaluations, self.k)]
        with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w") as archive:
            ranking = json.dumps([asdict(t) for t in top], indent=1).encode()
            archive.writestr(zipfile.ZipInfo(RANKING, date_time=ZIP_EPOCH), ranking)
            for model in top:
                info = zipfile.ZipInfo(member_name(model.steps), date_time=ZIP_EPOCH)
                archive.writestr(info, self.path(model.steps).read_bytes())
        return top


def read_archive(path: Path) -> list[tuple[TopModel, bytes]]:
    """The kept models of a ``top_models.zip``, best first: each with its model's bytes."""
    with zipfile.ZipFile(path) as archive:
        top = [TopModel(**entry) for entry in json.loads(archive.read(RANKING))]
        return [(model, archive.read(member_name(model.steps))) for model in top]


def load_model_bytes(data: bytes) -> Any:
    """A PPO model from the bytes of its zip (CPU)."""
    from stable_baselines3 import PPO

    return PPO.load(io.BytesIO(data), device="cpu")
