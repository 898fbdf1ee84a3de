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
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from cpd.config import PAPER_DEMO_EPISODES, DistillConfig, EvalConfig, PhysicsConfig
from cpd.demos.format import Demonstrations, load_checked_demos
from cpd.distill import (
    EpochLog,
    concatenate_experiences,
    distill,
    get_loss,
    make_strategy,
    make_student,
)
from cpd.distill.losses import DETERMINISTIC_EXPERT_STD
from cpd.distill.scores import (
    JOINT,
    JOINT_EXPERIENCE,
    ScoreMatrix,
    write_episode_scores,
    write_scores,
)
from cpd.distill.settings import (
    MEMORYLESS_STRATEGIES,
    PRIORITISED_STRATEGIES,
    relevant_distill_settings,
)
from cpd.distill.strategies import memory_episodes
from cpd.distill.student import DeterministicActor
from cpd.seeds import (
    STRATEGY_STREAM,
    STUDENT_STREAM,
    TRAINER_STREAM,
    derive_seed,
    expert_evaluation_seed,
)
from cpd.sim import EPISODE_STEPS
from cpd.sim.evaluate import (
    evaluate_on_objects,
    make_env,
)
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
class EpochRecord:
    """One row of ``train_log.csv``."""

    experience: int
    trained_on: str
    epoch: int
    loss: float
    samples: int
    samples_per_s: float
    seconds: float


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


def _demo_episodes(
    experiences: Sequence[Demonstrations], demo_paths: Sequence[str | os.PathLike[str]]
) -> int:
    """Episodes per demonstration, equal across the stream (M is a share of one)."""
    counts = {str(path): e.n_episodes for e, path in zip(experiences, demo_paths, strict=True)}
    if len(set(counts.values())) != 1:
        raise ValueError(
            "every demonstration of a stream must have the same number of episodes, since"
            f" the memory size is a share of one: {counts}"
        )
    return next(iter(counts.values()))


def distill_config_for(strategy: str, loss: str, settings: Mapping[str, Any]) -> DistillConfig:
    """The ``DistillConfig`` of a run from ``relevant_distill_settings`` and its loss."""
    if strategy in PRIORITISED_STRATEGIES and "priority" not in settings:
        raise ValueError(f"strategy {strategy} ranks episodes: settings need a 'priority' key")
    return DistillConfig.from_dict({"priority": UNUSED_PRIORITY, **settings, "loss": loss})


@dataclass
class _Progress:
    """Progress lines: per epoch with the experience's training ETA, per experience with
    the run's ETA (experiences counted as equal shares, evaluation included)."""

    label: str
    n_experiences: int
    epochs: int
    start: float = field(default_factory=time.monotonic)

    def epoch(self, experience: int, log: EpochLog) -> None:
        logger.info(
            "%s: experience %d/%d, epoch %d/%d, loss %.4g, %.0f samples/s, training ETA %.0f s",
            self.label,
            experience + 1,
            self.n_experiences,
            log.epoch,
            self.epochs,
            log.mean_loss,
            log.samples_per_s,
            (self.epochs - log.epoch) * log.seconds,
        )

    def experience(self, experience: int, scores: str) -> None:
        elapsed = time.monotonic() - self.start
        remaining = self.n_experiences - experience - 1
        logger.info(
            "%s: experience %d/%d done, scores [deg] %s; elapsed %.0f s, ETA %.0f s",
            self.label,
            experience + 1,
            self.n_experiences,
            scores,
            elapsed,
            elapsed / (experience + 1) * remaining,
        )


@dataclass(frozen=True)
class _EpochRecorder:
    """The trainer's ``on_epoch``: a ``train_log`` row and a progress line per epoch."""

    experience: int
    trained_on: str
    progress: _Progress
    records: list[EpochRecord]

    def __call__(self, log: EpochLog) -> None:
        self.records.append(
            EpochRecord(
                self.experience,
                self.trained_on,
                log.epoch,
                log.mean_loss,
                log.samples,
                log.samples_per_s,
                log.seconds,
            )
        )
        self.progress.epoch(self.experience, log)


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
    demonstration; ``memory_episodes`` gives what is kept) and must be None for Naive,
    Cumulative and Joint. ``distill_cfg.loss`` is ignored in favour of ``loss``. After each
    experience ``i`` the student is written to ``student_after_{i}_{object}.zip`` and
    evaluated with deterministic actions for ``eval_cfg.episodes`` episodes on every object;
    at the end ``student.zip``, ``scores.csv``, ``train_log.csv`` and ``meta.json`` (with
    provenance; ``code`` is the caller's hash of the code run) are written, each atomically.
    """
    check_memory_size(strategy, memory_size)
    get_loss(loss)
    start = time.monotonic()
    experiences = [load_checked_demos(path) for path in demo_paths]
    objects = _stream_objects(experiences, demo_paths)
    stream = (
        [concatenate_experiences(experiences, JOINT_EXPERIENCE)]
        if strategy == JOINT
        else experiences
    )
    names = tuple(e.object_name for e in stream)
    seeds = RunSeeds.derive(run, len(stream), eval_cfg.seed)
    files = RunFiles.in_dir(out_dir, names)
    kept = None
    if memory_size is not None:
        demo_episodes = _demo_episodes(experiences, demo_paths)
        kept = memory_episodes(memory_size, demo_episodes)
        logger.info(
            "M = %d: the memory keeps %d of a demonstration's %d episodes (%.0f%%, the"
            " paper's share M / %d)",
            memory_size,
            kept,
            demo_episodes,
            100 * kept / demo_episodes,
            PAPER_DEMO_EPISODES,
        )
    continual_strategy = make_strategy(
        strategy,
        memory_size_episodes=kept,
        episode_length=EPISODE_STEPS,
        seed=seeds.strategy,
        priority=distill_cfg.priority,
    )
    observation_space, action_space = _spaces(objects[0], physics_cfg)
    _check_shapes(experiences, demo_paths, observation_space, action_space)
    student = make_student(observation_space, action_space, seeds.student)
    actor = DeterministicActor(student)  # PPO.predict's actions, without its overhead

    label = f"{strategy}{'' if memory_size is None else f' M{memory_size}'} {loss} run {run}"
    progress = _Progress(label, len(stream), distill_cfg.epochs)
    if loss == "kl":
        logger.info(
            "%s: the loss is the paper's KL to N(a*, sigma*^2) with sigma* = %g, so values "
            "of order 1e12 are expected (cpd.distill.losses)",
            label,
            DETERMINISTIC_EXPERT_STD,
        )
    scores = np.zeros((len(stream), len(objects)), dtype=np.float64)
    episodes = np.zeros((len(stream), len(objects), eval_cfg.episodes), dtype=np.float64)
    train_log: list[EpochRecord] = []
    data_sizes: list[dict[str, int]] = []
    for i, experience in enumerate(stream):
        data = continual_strategy.training_data(experience)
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
            seed=seeds.trainer[i],
            on_epoch=_EpochRecorder(i, experience.object_name, progress, train_log),
        )
        continual_strategy.observe(student, loss)
        continual_strategy.update(experience)
        save_model(student, files.students_after[i])
        row = evaluate_on_objects(
            actor, objects, physics_cfg, eval_cfg.episodes, seeds.evaluation[i]
        )
        scores[i] = [row[name].mean_score for name in objects]
        episodes[i] = [row[name].scores for name in objects]
        summary = ", ".join(
            f"{name} {score:.1f}" for name, score in zip(objects, scores[i], strict=True)
        )
        progress.experience(i, summary)

    matrix = ScoreMatrix(names, objects, scores)
    with atomic_path(files.student) as tmp:
        shutil.copyfile(files.students_after[-1], tmp)
    write_scores(files.scores, matrix)
    write_episode_scores(files.episodes, matrix, episodes)
    rows = [asdict(r) for r in train_log]
    write_rows(
        files.train_log, TRAIN_LOG_COLUMNS, [{k: r[k] for k in TRAIN_LOG_COLUMNS} for r in rows]
    )
    wall_s = time.monotonic() - start
    provenance = make_provenance(
        "distill",
        {
            "strategy": strategy,
            "memory_size": memory_size,
            "memory_episodes": kept,
            "loss": loss,
            "run": run,
            "stream": list(objects),
            "distill": relevant_distill_settings(strategy, asdict(distill_cfg)),
            "eval": asdict(eval_cfg),
            "physics": asdict(physics_cfg),
        },
        code,
        seed=run,
        inputs=demo_paths,
        at=files.meta,
    )
    write_json(
        files.meta,
        {
            "provenance": provenance.to_dict(),
            "seeds": asdict(seeds),
            "experiences": list(names),
            "objects": list(objects),
            "training_transitions": data_sizes,
            "students_sha256": {p.name: sha256_file(p) for p in files.students_after},
        },
    )
    epochs = [{k: r[k] for k in TIMING_COLUMNS} for r in rows]
    write_json(files.timing, {"wall_s": wall_s, "epochs": epochs})
    logger.info("%s: done in %.0f s, wrote %s", label, wall_s, files.scores.parent)
    return RunResult(matrix, seeds, files, tuple(train_log), wall_s)


def _stream_objects(
    experiences: Sequence[Demonstrations], demo_paths: Sequence[str | os.PathLike[str]]
) -> tuple[str, ...]:
    if not experiences:
        raise ValueError("run_stream needs at least one demonstration file")
    objects = tuple(e.object_name for e in experiences)
    if len(set(objects)) != len(objects):
        described = ", ".join(f"{p} ({o})" for p, o in zip(demo_paths, objects, strict=True))
        raise ValueError(f"each object may appear once in a stream, got {described}")
    return objects


def _spaces(object_name: str, physics: PhysicsConfig) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """The task's spaces (the same for every object: the one-hot spans the whole catalog)."""
    env = make_env(object_name, physics)
    try:
        return env.observation_space, env.action_space
    finally:
        env.close()


def _check_shapes(
    experiences: Sequence[Demonstrations],
    demo_paths: Sequence[str | os.PathLike[str]],
    observation_space: gym.spaces.Box,
    action_space: gym.spaces.Box,
) -> None:
    for path, experience in zip(demo_paths, experiences, strict=True):
        obs_dim, act_dim = experience.obs.shape[1], experience.actions.shape[1]
        if (obs_dim,) != observation_space.shape or (act_dim,) != action_space.shape:
            raise ValueError(
                f"{path}: observations of size {obs_dim} and actions of size {act_dim}, "
                f"the simulator has {observation_space.shape} and {action_space.shape}; "
                "resample the demonstrations with the current simulator"
            )
