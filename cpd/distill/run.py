"""One continual-distillation run: a stream of experiences, a student, its score matrix.

``run_stream`` is the whole experiment for one (strategy, M, loss, run): a blank student
is distilled experience after experience, and after each one it is saved and evaluated on
every object of the stream, future ones included, giving the score matrix ``S[i, j]``
(degrees; rows experiences, columns objects in stream order). Joint has one experience,
all demonstrations concatenated, hence a 1 x n_objects matrix.

Seeds: see ``cpd.seeds``; score files: ``cpd.distill.scores``.
"""

from __future__ import annotations

import logging
import os
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3 import PPO

from cpd.config import PAPER_DEMO_EPISODES, DistillConfig, EvalConfig, PhysicsConfig
from cpd.distill import distill, get_loss, make_strategy, make_student
from cpd.distill.base import Strategy
from cpd.distill.losses import DETERMINISTIC_EXPERT_STD
from cpd.distill.progress import EpochRecord, EpochRecorder, Progress
from cpd.distill.scores import ScoreMatrix, write_episode_scores, write_scores
from cpd.distill.settings import (
    MEMORYLESS_STRATEGIES,
    PRIORITISED_STRATEGIES,
    relevant_distill_settings,
)
from cpd.distill.strategies import episodes_kept
from cpd.distill.stream import Stream, load_stream
from cpd.distill.student import DeterministicActor
from cpd.seeds import (
    STRATEGY_STREAM,
    STUDENT_STREAM,
    TRAINER_STREAM,
    derive_seed,
    expert_evaluation_seed,
)
from cpd.sim import EPISODE_STEPS
from cpd.sim.evaluate import evaluate_on_objects
from cpd.store.models import save_model
from cpd.store.provenance import atomic_path, make_provenance, sha256_file, write_json
from cpd.store.rows import write_rows

logger = logging.getLogger(__name__)

UNUSED_PRIORITY = "return"
"""``DistillConfig.priority`` given to strategies that ignore it."""

STUDENT_FILE = "student.zip"
SCORES_FILE = "scores.csv"
EPISODES_FILE = "episodes.csv"
TRAIN_LOG_FILE = "train_log.csv"
META_FILE = "meta.json"
TIMING_FILE = "timing.json"
"""Wall times and rates: apart from the other files, so equal inputs give equal bytes."""

TRAIN_LOG_COLUMNS = ("experience", "trained_on", "epoch", "loss", "samples")
TIMING_COLUMNS = ("experience", "epoch", "samples_per_s", "seconds")


@dataclass(frozen=True)
class RunSeeds:
    """Every seed of one run (see the module docstring for how they derive)."""

    run: int
    student: int
    strategy: int
    trainer: tuple[int, ...]  # per experience
    evaluation: tuple[int, ...]  # per experience

    @classmethod
    def derive(cls, run: int, n_experiences: int, eval_seed: int) -> RunSeeds:
        return cls(
            run=run,
            student=derive_seed(run, STUDENT_STREAM),
            strategy=derive_seed(run, STRATEGY_STREAM),
            trainer=tuple(derive_seed(run, TRAINER_STREAM, i) for i in range(n_experiences)),
            evaluation=tuple(expert_evaluation_seed(eval_seed) for _ in range(n_experiences)),
        )


def student_after_name(experience: int, trained_on: str) -> str:
    """File name of the student saved after experience ``experience`` (0-based)."""
    return f"student_after_{experience}_{trained_on}.zip"


@dataclass(frozen=True)
class RunFiles:
    """The files ``run_stream`` writes into its output directory."""

    student: Path
    scores: Path
    episodes: Path  # every evaluation episode behind ``scores``
    train_log: Path
    meta: Path
    timing: Path
    students_after: tuple[Path, ...]  # one per experience

    @classmethod
    def in_dir(cls, out_dir: str | os.PathLike[str], experiences: Sequence[str]) -> RunFiles:
        out = Path(out_dir)
        return cls(
            student=out / STUDENT_FILE,
            scores=out / SCORES_FILE,
            episodes=out / EPISODES_FILE,
            train_log=out / TRAIN_LOG_FILE,
            meta=out / META_FILE,
            timing=out / TIMING_FILE,
            students_after=tuple(
                out / student_after_name(i, name) for i, name in enumerate(experiences)
            ),
        )


@dataclass(frozen=True)
class RunResult:
    """What one continual run produced; the same numbers are in ``files``."""

    matrix: ScoreMatrix
    seeds: RunSeeds
    files: RunFiles
    train_log: tuple[EpochRecord, ...]
    wall_s: float

    @property
    def scores(self) -> np.ndarray:
        return self.matrix.scores


def check_memory_size(strategy: str, memory_size: int | None) -> None:
    """Memoryless strategies take no M (so their results cannot depend on it), replay needs one."""
    if strategy in MEMORYLESS_STRATEGIES:
        if memory_size is not None:
            raise ValueError(
                f"strategy {strategy} keeps no memory: memory_size must be None, got {memory_size}"
            )
    elif memory_size is None or memory_size < 1:
        raise ValueError(
            f"strategy {strategy} needs a memory_size M >= 1 (episodes), got {memory_size}"
        )


def distill_config_for(strategy: str, loss: str, settings: Mapping[str, Any]) -> DistillConfig:
    """The ``DistillConfig`` of a run from ``relevant_distill_settings`` and its loss."""
    if strategy in PRIORITISED_STRATEGIES and "priority" not in settings:
        raise ValueError(f"strategy {strategy} ranks episodes: settings need a 'priority' key")
    return DistillConfig.from_dict({"priority": UNUSED_PRIORITY, **settings, "loss": loss})


@dataclass(frozen=True)
class RunSpec:
    """The settings of one run, as ``run_stream`` takes them."""

    strategy: str
    memory_size: int | None
    loss: str
    run: int
    distill: DistillConfig
    eval: EvalConfig
    physics: PhysicsConfig


@dataclass
class _Run:
    """One run set up and ready to train: everything ``run_stream`` prepared."""

    spec: RunSpec
    label: str
    stream: Stream
    memory_episodes: int | None  # episodes a memory of size M keeps; None without M
    seeds: RunSeeds
    files: RunFiles
    strategy: Strategy
    student: PPO
    progress: Progress


@dataclass(frozen=True)
class _Trained:
    """What the loop over experiences produced, before anything is written."""

    scores: np.ndarray  # (experiences, objects), degrees
    episodes: np.ndarray  # (experiences, objects, evaluation episodes)
    train_log: tuple[EpochRecord, ...]
    data_sizes: tuple[dict[str, int], ...]


def run_stream(
    demo_paths: Sequence[str | os.PathLike[str]],
    strategy: str,
    memory_size: int | None,
    loss: str,
    run: int,
    distill_cfg: DistillConfig,
    eval_cfg: EvalConfig,
    physics_cfg: PhysicsConfig,
    out_dir: str | os.PathLike[str],
    *,
    code: str,
) -> RunResult:
    """Distil the demonstrations at ``demo_paths`` (stream order) into one blank student.

    ``memory_size`` is M for the replay strategies (episodes of a paper-sized
    demonstration; ``episodes_kept`` gives what is kept) and must be None for Naive,
    Cumulative and Joint. ``distill_cfg.loss`` is ignored in favour of ``loss``. After each
    experience ``i`` the student is written to ``student_after_{i}_{object}.zip`` and
    evaluated with deterministic actions for ``eval_cfg.episodes`` episodes on every object;
    at the end ``student.zip``, ``scores.csv``, ``train_log.csv`` and ``meta.json`` (with
    provenance; ``code`` is the caller's hash of the code run) are written, each atomically.
    """
    start = time.monotonic()
    spec = RunSpec(strategy, memory_size, loss, run, distill_cfg, eval_cfg, physics_cfg)
    prepared = _prepare(spec, demo_paths, out_dir)
    trained = _train_and_evaluate(prepared)
    matrix = ScoreMatrix(prepared.stream.names, prepared.stream.objects, trained.scores)
    _write(prepared, trained, matrix)
    wall_s = time.monotonic() - start
    config = {
        "strategy": strategy,
        "memory_size": memory_size,
        "memory_episodes": prepared.memory_episodes,
        "loss": loss,
        "run": run,
        "stream": list(prepared.stream.objects),
        "distill": relevant_distill_settings(strategy, asdict(distill_cfg)),
        "eval": asdict(eval_cfg),
        "physics": asdict(physics_cfg),
    }
    provenance = make_provenance(
        "distill", config, code, seed=run, inputs=demo_paths, at=prepared.files.meta
    )
    _write_meta(prepared, trained, provenance.to_dict(), wall_s)
    out = prepared.files.scores.parent
    logger.info("%s: done in %.0f s, wrote %s", prepared.label, wall_s, out)
    return RunResult(matrix, prepared.seeds, prepared.files, trained.train_log, wall_s)


def _prepare(
    spec: RunSpec, demo_paths: Sequence[str | os.PathLike[str]], out_dir: str | os.PathLike[str]
) -> _Run:
    """Check the settings and the stream, then the blank student and the strategy."""
    strategy, memory_size, loss, run = spec.strategy, spec.memory_size, spec.loss, spec.run
    distill_cfg, eval_cfg, physics_cfg = spec.distill, spec.eval, spec.physics
    check_memory_size(strategy, memory_size)
    get_loss(loss)
    stream = load_stream(demo_paths, strategy, physics_cfg)
    seeds = RunSeeds.derive(run, len(stream.experiences), eval_cfg.seed)
    memory_episodes = None
    if memory_size is not None:
        demo_episodes = stream.episodes_per_demo()
        memory_episodes = episodes_kept(memory_size, demo_episodes)
        logger.info(
            "M = %d: the memory keeps %d of a demonstration's %d episodes (%.0f%%, the"
            " paper's share M / %d)",
            memory_size,
            memory_episodes,
            demo_episodes,
            100 * memory_episodes / demo_episodes,
            PAPER_DEMO_EPISODES,
        )
    continual_strategy = make_strategy(
        strategy,
        memory_episodes=memory_episodes,
        episode_length=EPISODE_STEPS,
        seed=seeds.strategy,
        priority=distill_cfg.priority,
    )
    student = make_student(stream.observation_space, stream.action_space, seeds.student)
    label = f"{strategy}{'' if memory_size is None else f' M{memory_size}'} {loss} run {run}"
    if loss == "kl":
        logger.info(
            "%s: the loss is the paper's KL to N(a*, sigma*^2) with sigma* = %g, so values "
            "of order 1e12 are expected (cpd.distill.losses)",
            label,
            DETERMINISTIC_EXPERT_STD,
        )
    return _Run(
        spec=spec,
        label=label,
        stream=stream,
        memory_episodes=memory_episodes,
        seeds=seeds,
        files=RunFiles.in_dir(out_dir, stream.names),
        strategy=continual_strategy,
        student=student,
        progress=Progress(label, len(stream.experiences), distill_cfg.epochs),
    )


def _train_and_evaluate(prepared: _Run) -> _Trained:
    """Per experience: distil, let the strategy observe and commit, save the student, score
    it on every object of the stream."""
    loss, distill_cfg = prepared.spec.loss, prepared.spec.distill
    eval_cfg, physics_cfg = prepared.spec.eval, prepared.spec.physics
    stream, student, strategy = prepared.stream, prepared.student, prepared.strategy
    actor = DeterministicActor(student)  # PPO.predict's actions, without its overhead
    shape = (len(stream.experiences), len(stream.objects))
    scores = np.zeros(shape, dtype=np.float64)
    episodes = np.zeros((*shape, eval_cfg.episodes), dtype=np.float64)
    train_log: list[EpochRecord] = []
    data_sizes: list[dict[str, int]] = []
    for i, experience in enumerate(stream.experiences):
        data = strategy.training_data(experience)
        data_sizes.append(
            {
                "current": data.current.n_transitions,
                "memory": 0 if data.memory is None else data.memory.n_transitions,
            }
        )
        distill(
            student,
            data,
            loss,
            epochs=distill_cfg.epochs,
            batch_size=distill_cfg.batch_size,
            optimizer=distill_cfg.optimizer,
            lr=distill_cfg.lr,
            seed=prepared.seeds.trainer[i],
            on_epoch=EpochRecorder(i, experience.object_name, prepared.progress, train_log),
        )
        strategy.observe(student, loss)
        strategy.update(experience)
        save_model(student, prepared.files.students_after[i])
        row = evaluate_on_objects(
            actor, stream.objects, physics_cfg, eval_cfg.episodes, prepared.seeds.evaluation[i]
        )
        scores[i] = [row[name].mean_score for name in stream.objects]
        episodes[i] = [row[name].scores for name in stream.objects]
        summary = ", ".join(
            f"{name} {score:.1f}" for name, score in zip(stream.objects, scores[i], strict=True)
        )
        prepared.progress.experience(i, summary)
    return _Trained(scores, episodes, tuple(train_log), tuple(data_sizes))


def _write(prepared: _Run, trained: _Trained, matrix: ScoreMatrix) -> None:
    """The final student, the score files and the training log, each atomically."""
    files = prepared.files
    with atomic_path(files.student) as tmp:
        shutil.copyfile(files.students_after[-1], tmp)
    write_scores(files.scores, matrix)
    write_episode_scores(files.episodes, matrix, trained.episodes)
    rows = [asdict(r) for r in trained.train_log]
    write_rows(
        files.train_log, TRAIN_LOG_COLUMNS, [{k: r[k] for k in TRAIN_LOG_COLUMNS} for r in rows]
    )


def _write_meta(
    prepared: _Run, trained: _Trained, provenance: dict[str, Any], wall_s: float
) -> None:
    """``meta.json`` (what made the run; equal inputs, equal bytes) and ``timing.json``."""
    files = prepared.files
    write_json(
        files.meta,
        {
            "provenance": provenance,
            "seeds": asdict(prepared.seeds),
            "experiences": list(prepared.stream.names),
            "objects": list(prepared.stream.objects),
            "training_transitions": list(trained.data_sizes),
            "students_sha256": {p.name: sha256_file(p) for p in files.students_after},
        },
    )
    epochs = [{k: getattr(r, k) for k in TIMING_COLUMNS} for r in trained.train_log]
    write_json(files.timing, {"wall_s": wall_s, "epochs": epochs})
