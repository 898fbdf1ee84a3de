"""One continual-distillation run: a stream of experiences, a student, its score matrix.

``run_stream`` is the whole experiment for one (strategy, M, loss, run): a blank student
is distilled experience after experience, and after each one it is saved and evaluated on
every object of the stream, future ones included, giving the score matrix ``S[i, j]``
(degrees; rows experiences, columns objects in stream order). Joint has one experience,
all demonstrations concatenated, hence a 1 x n_objects matrix.

The first experience is the same training and evaluation for every strategy that
trains on it alone (``Strategy.shares_first_experience``): their seeds do not depend on the
strategy. ``run_first_experience`` computes it once per (loss, run), and ``run_stream``
given its files starts from it, writing bit for bit what it would have computed.

Seeds: see ``cpd.seeds``; score files: ``cpd.distill.scores``.
"""

from __future__ import annotations

import json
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
from cpd.demos.record import Demonstrations
from cpd.distill import distill, get_loss, make_strategy, make_student
from cpd.distill.base import Strategy, TrainingData, Transitions
from cpd.distill.losses import DETERMINISTIC_EXPERT_STD
from cpd.distill.progress import EpochRecord, EpochRecorder, Progress
from cpd.distill.scores import ScoreMatrix, write_episode_scores, write_scores
from cpd.distill.settings import (
    FIRST_SHARED_STRATEGIES,
    FIRST_STRATEGY,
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
from cpd.store.provenance import (
    atomic_path,
    make_provenance,
    sha256_file,
    write_json,
)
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
FIRST_FILE = "first.json"
"""What the shared first experience produced, beside its student (run_first_experience)."""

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
class _Step:
    """What one experience produced: the student's scores after it and how it trained."""

    scores: np.ndarray  # (objects,), degrees
    episodes: np.ndarray  # (objects, evaluation episodes)
    train_log: tuple[EpochRecord, ...]
    data_size: dict[str, int]  # transitions trained on: current, memory


@dataclass(frozen=True)
class _Trained:
    """What the loop over experiences produced, before anything is written."""

    scores: np.ndarray  # (experiences, objects), degrees
    episodes: np.ndarray  # (experiences, objects, evaluation episodes)
    train_log: tuple[EpochRecord, ...]
    data_sizes: tuple[dict[str, int], ...]


@dataclass(frozen=True)
class FirstExperience:
    """The first experience of one (loss, run), computed once (``run_first_experience``)
    for every strategy in ``FIRST_SHARED_STRATEGIES``: the student after it and its record.

    ``settings`` are what it depends on (``first_settings``); a run refuses a record whose
    settings differ from its own.
    """

    record: Path  # first.json
    student: Path  # student_after_0_{object}.zip
    settings: dict[str, Any]
    trained_on: str
    objects: tuple[str, ...]
    scores: tuple[float, ...]
    episodes: tuple[tuple[float, ...], ...]
    train_log: tuple[EpochRecord, ...]  # timings None: the first job timed them
    data_size: dict[str, int]

    @classmethod
    def load(
        cls, record: str | os.PathLike[str], student: str | os.PathLike[str]
    ) -> FirstExperience:
        """The record at ``record`` with its student at ``student``, checked against it."""
        record, student = Path(record), Path(student)
        content = json.loads(record.read_text())
        if sha256_file(student) != content["student_sha256"]:
            raise ValueError(
                f"{student} is not the student {record} recorded (sha256 differs): "
                "rerun rule distill_first for this loss and run"
            )
        return cls(
            record=record,
            student=student,
            settings=content["settings"],
            trained_on=content["trained_on"],
            objects=tuple(content["objects"]),
            scores=tuple(content["scores"]),
            episodes=tuple(tuple(row) for row in content["episodes"]),
            train_log=tuple(
                EpochRecord(**row, samples_per_s=None, seconds=None) for row in content["train_log"]
            ),
            data_size=dict(content["data_size"]),
        )


def first_settings(spec: RunSpec, objects: Sequence[str]) -> dict[str, Any]:
    """What a run's first experience depends on: the same for every strategy that shares it
    (the distill keys Naive reads; seeds derive from ``run`` alone), as JSON values."""
    settings = {
        "loss": spec.loss,
        "run": spec.run,
        "stream": list(objects),
        "distill": relevant_distill_settings(FIRST_STRATEGY, asdict(spec.distill)),
        "eval": asdict(spec.eval),
        "physics": asdict(spec.physics),
    }
    return json.loads(json.dumps(settings))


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
    first: FirstExperience | None = None,
) -> RunResult:
    """Distil the demonstrations at ``demo_paths`` (stream order) into one blank student.

    ``memory_size`` is M for the replay strategies (episodes of a paper-sized
    demonstration; ``episodes_kept`` gives what is kept) and must be None for Naive,
    Cumulative and Joint. ``distill_cfg.loss`` is ignored in favour of ``loss``. After each
    experience ``i`` the student is written to ``student_after_{i}_{object}.zip`` and
    evaluated with deterministic actions for ``eval_cfg.episodes`` episodes on every object;
    at the end ``student.zip``, ``scores.csv``, ``train_log.csv`` and ``meta.json`` (with
    provenance; ``code`` is the caller's hash of the code run) are written, each atomically.
    With ``first`` (a strategy of ``FIRST_SHARED_STRATEGIES`` only), the first experience
    is taken from it instead of computed: the same files, bit for bit.
    """
    start = time.monotonic()
    spec = RunSpec(strategy, memory_size, loss, run, distill_cfg, eval_cfg, physics_cfg)
    if first is not None and strategy not in FIRST_SHARED_STRATEGIES:
        raise ValueError(
            f"strategy {strategy} does not train on its first experience alone, so it cannot "
            f"start from a shared one; strategies that can: {', '.join(FIRST_SHARED_STRATEGIES)}"
        )
    prepared = _prepare(spec, demo_paths, out_dir)
    if first is not None:
        _check_first(prepared, first)
    trained = _train_and_evaluate(prepared, first)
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
    inputs = [*demo_paths, *(() if first is None else (first.record, first.student))]
    provenance = make_provenance(
        "distill", config, code, seed=run, inputs=inputs, at=prepared.files.meta
    )
    _write_meta(prepared, trained, provenance.to_dict(), wall_s)
    out = prepared.files.scores.parent
    logger.info("%s: done in %.0f s, wrote %s", prepared.label, wall_s, out)
    return RunResult(matrix, prepared.seeds, prepared.files, trained.train_log, wall_s)


def run_first_experience(
    demo_paths: Sequence[str | os.PathLike[str]],
    loss: str,
    run: int,
    distill_cfg: DistillConfig,
    eval_cfg: EvalConfig,
    physics_cfg: PhysicsConfig,
    out_dir: str | os.PathLike[str],
    *,
    code: str,
) -> FirstExperience:
    """The first experience of the stream at ``demo_paths`` for ``loss`` and ``run``, as
    every strategy of ``FIRST_SHARED_STRATEGIES`` would compute it: the student after it
    (``student_after_0_{object}.zip``) and ``first.json`` (its scores on every object, its
    training log, what it depends on, provenance) in ``out_dir``, each atomically. Equal
    inputs give equal bytes; the epochs' timings go to the job's log only."""
    start = time.monotonic()
    spec = RunSpec(FIRST_STRATEGY, None, loss, run, distill_cfg, eval_cfg, physics_cfg)
    prepared = _prepare(spec, demo_paths, out_dir, shared_first=True)
    experience = prepared.stream.experiences[0]
    step = _train_step(prepared, 0, experience, DeterministicActor(prepared.student))
    _log_experience(prepared, 0, step)
    settings = first_settings(spec, prepared.stream.objects)
    student = prepared.files.students_after[0]
    record = Path(out_dir) / FIRST_FILE
    provenance = make_provenance(
        "distill_first", settings, code, seed=run, inputs=demo_paths, at=record
    )
    write_json(
        record,
        {
            "provenance": provenance.to_dict(),
            "settings": settings,
            "trained_on": experience.object_name,
            "objects": list(prepared.stream.objects),
            "scores": step.scores.tolist(),
            "episodes": step.episodes.tolist(),
            "train_log": [{k: getattr(r, k) for k in TRAIN_LOG_COLUMNS} for r in step.train_log],
            "data_size": step.data_size,
            "student_sha256": sha256_file(student),
        },
    )
    logger.info("%s: done in %.0f s, wrote %s", prepared.label, time.monotonic() - start, record)
    return FirstExperience.load(record, student)


def _prepare(
    spec: RunSpec,
    demo_paths: Sequence[str | os.PathLike[str]],
    out_dir: str | os.PathLike[str],
    *,
    shared_first: bool = False,
) -> _Run:
    """Check the settings and the stream, then the blank student and the strategy
    (``shared_first``: for the first experience only, as ``run_first_experience`` runs it)."""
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
    if shared_first:
        label = f"first experience {loss} run {run}"
    else:
        label = f"{strategy}{'' if memory_size is None else f' M{memory_size}'} {loss} run {run}"
    if loss == "kl":
        logger.info(
            "%s: the loss is the paper's KL to N(a*, sigma*^2) with sigma* = %g, so values "
            "of order 1e12 are expected (cpd.distill.losses)",
            label,
            DETERMINISTIC_EXPERT_STD,
        )
    n_experiences = 1 if shared_first else len(stream.experiences)
    return _Run(
        spec=spec,
        label=label,
        stream=stream,
        memory_episodes=memory_episodes,
        seeds=seeds,
        files=RunFiles.in_dir(out_dir, stream.names),
        strategy=continual_strategy,
        student=student,
        progress=Progress(label, n_experiences, distill_cfg.epochs),
    )


def _check_first(prepared: _Run, first: FirstExperience) -> None:
    """Refuse a shared first experience made with other settings (the stream's objects
    among them, so another first object too)."""
    expected = first_settings(prepared.spec, prepared.stream.objects)
    if first.settings != expected:
        differ = sorted(k for k in expected if first.settings.get(k) != expected[k])
        raise ValueError(
            f"{first.record} was computed with other settings than {prepared.label} "
            f"({', '.join(differ)} differ): rerun rule distill_first for this loss and run"
        )


def _train_and_evaluate(prepared: _Run, first: FirstExperience | None = None) -> _Trained:
    """Per experience: distil (or, for the first, take ``first``), save the student, score
    it on every object of the stream."""
    actor = DeterministicActor(prepared.student)  # PPO.predict's actions, without its overhead
    steps = []
    for i, experience in enumerate(prepared.stream.experiences):
        if i == 0 and first is not None:
            step = _shared_step(prepared, experience, first)
        else:
            step = _train_step(prepared, i, experience, actor)
        _log_experience(prepared, i, step)
        steps.append(step)
    return _Trained(
        scores=np.stack([s.scores for s in steps]),
        episodes=np.stack([s.episodes for s in steps]),
        train_log=tuple(r for s in steps for r in s.train_log),
        data_sizes=tuple(s.data_size for s in steps),
    )


def _train_step(
    prepared: _Run, i: int, experience: Demonstrations, actor: DeterministicActor
) -> _Step:
    """Distil experience ``i``, let the strategy observe and commit, save and score."""
    loss, distill_cfg = prepared.spec.loss, prepared.spec.distill
    student, strategy = prepared.student, prepared.strategy
    data = strategy.training_data(experience)
    records: list[EpochRecord] = []
    distill(
        student,
        data,
        loss,
        epochs=distill_cfg.epochs,
        batch_size=distill_cfg.batch_size,
        optimizer=distill_cfg.optimizer,
        lr=distill_cfg.lr,
        seed=prepared.seeds.trainer[i],
        on_epoch=EpochRecorder(i, experience.object_name, prepared.progress, records),
    )
    strategy.observe(student, loss)
    strategy.update(experience)
    save_model(student, prepared.files.students_after[i])
    eval_cfg = prepared.spec.eval
    row = evaluate_on_objects(
        actor,
        prepared.stream.objects,
        prepared.spec.physics,
        eval_cfg.episodes,
        prepared.seeds.evaluation[i],
    )
    objects = prepared.stream.objects
    return _Step(
        scores=np.array([row[name].mean_score for name in objects], dtype=np.float64),
        episodes=np.array([row[name].scores for name in objects], dtype=np.float64),
        train_log=tuple(records),
        data_size=_data_size(data),
    )


def _shared_step(prepared: _Run, experience: Demonstrations, first: FirstExperience) -> _Step:
    """The first experience from ``first``: its student loaded into the run's, the strategy
    shown what it would have trained on (checked to be the experience alone) and then the
    student, as after training."""
    student, strategy = prepared.student, prepared.strategy
    data = strategy.training_data(experience)
    _check_trains_alone(prepared.spec.strategy, data, experience)
    student.set_parameters(str(first.student), exact_match=True, device="cpu")
    student.policy.set_training_mode(False)  # as distill leaves it
    strategy.observe(student, prepared.spec.loss)
    strategy.update(experience)
    with atomic_path(prepared.files.students_after[0]) as tmp:
        shutil.copyfile(first.student, tmp)
    logger.info("%s: experience 1 is the shared first experience %s", prepared.label, first.record)
    return _Step(
        scores=np.array(first.scores, dtype=np.float64),
        episodes=np.array(first.episodes, dtype=np.float64),
        train_log=first.train_log,
        data_size=dict(first.data_size),
    )


def _check_trains_alone(strategy: str, data: TrainingData, experience: Demonstrations) -> None:
    """A strategy that shares the first experience must train on exactly that experience."""
    alone = Transitions.from_demonstrations(experience)
    fields = ("obs", "actions", "action_mean", "action_log_std")
    if (
        data.memory is not None
        or data.penalty is not None
        or not all(np.array_equal(getattr(data.current, f), getattr(alone, f)) for f in fields)
    ):
        raise RuntimeError(
            f"{strategy} declares shares_first_experience, but its first training data is not "
            "the first experience alone: set shares_first_experience = False on its class"
        )


def _data_size(data: TrainingData) -> dict[str, int]:
    return {
        "current": data.current.n_transitions,
        "memory": 0 if data.memory is None else data.memory.n_transitions,
    }


def _log_experience(prepared: _Run, i: int, step: _Step) -> None:
    objects = prepared.stream.objects
    summary = ", ".join(
        f"{name} {score:.1f}" for name, score in zip(objects, step.scores, strict=True)
    )
    prepared.progress.experience(i, summary)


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
    """``meta.json`` (what made the run; equal inputs, equal bytes) and ``timing.json``
    (the epochs this job trained; a shared first experience was timed by its own job)."""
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
    epochs = [
        {k: getattr(r, k) for k in TIMING_COLUMNS}
        for r in trained.train_log
        if r.seconds is not None
    ]
    write_json(files.timing, {"wall_s": wall_s, "epochs": epochs})
