"""PPO experts: training with evaluation and resumable checkpoints, and seed selection.

One expert is one (object, seed) pair trained with stable-baselines3 PPO
(``MlpPolicy`` defaults: separate [64, 64] tanh networks). After every PPO
update the policy may be evaluated (every ``eval_every`` steps, deterministic
actions) and a checkpoint is written, so a killed job that is started again
continues from its last update instead of from step 0.

Resuming restores the model, optimiser, step counters, evaluation history and
the Python, NumPy, torch and environment random states; the environments
restart from a reset, which depends on nothing that ran before it, so a
resumed run matches an uninterrupted one exactly whenever rollouts end on
episode boundaries (``n_steps`` a multiple of 100 and no episode ended early by
the object leaving the hand).
"""

from __future__ import annotations

import csv
import functools
import json
import logging
import operator
import pickle
import random
import shutil
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from cpd.attempts import ExpertLock, slice_callback
from cpd.codehash import environment
from cpd.config import PhysicsConfig, PPOConfig
from cpd.evaluate import make_env, run_episodes
from cpd.provenance import Provenance, atomic_path, config_hash, sha256_file, write_json

log = logging.getLogger(__name__)

EVALUATION_COLUMNS = ("steps", "return", "score", "return_std", "score_std")
"""Columns of ``evaluations.csv``: the learning curve (``score`` in degrees)."""


@dataclass(frozen=True)
class ExpertFiles:
    """The outputs of one expert training job."""

    best_model: Path
    final_model: Path
    evaluations: Path
    meta: Path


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
        if not self.evaluations:
            return None
        return max(self.evaluations, key=lambda e: (e.mean_return, -e.steps))


@dataclass(frozen=True)
class TrainResult:
    """Summary of a finished expert training, also written to ``meta.json``."""

    object_name: str
    seed: int
    total_timesteps: int
    resumed_from_step: int
    best_step: int
    best_return: float
    best_score: float  # degrees
    final_return: float
    final_score: float  # degrees
    wall_s: float
    steps_per_s: float


def _capture_rng(env: DummyVecEnv) -> dict[str, Any]:
    return {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": torch.get_rng_state(),
        # Checkpoints follow the reset that began each env's current episode;
        # the resumed job's first reset must draw that episode's start again.
        "envs": [e.unwrapped.reset_rng_state for e in env.envs],
    }


def _restore_rng(env: DummyVecEnv, rng: Mapping[str, Any]) -> None:
    random.setstate(rng["python"])
    np.random.set_state(rng["numpy"])
    torch.set_rng_state(rng["torch"])
    for e, state in zip(env.envs, rng["envs"], strict=True):
        generator = np.random.Generator(np.random.PCG64())
        generator.bit_generator.state = state
        e.unwrapped.np_random = generator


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

    def save(self, model: PPO, state: TrainingState, best_model: Path | None) -> Path:
        """Write model, state and the best model so far as the newest checkpoint."""
        step_dir = self.directory / f"step{state.num_timesteps:012d}"
        partial = self.directory / f".{step_dir.name}.partial"
        shutil.rmtree(partial, ignore_errors=True)
        partial.mkdir(parents=True)
        model.save(partial / "model.zip")
        if best_model is not None:
            shutil.copyfile(best_model, partial / "best_model.zip")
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


def _duration(seconds: float) -> str:
    """``h:mm:ss`` for a log line; ``?`` while no rate is known yet."""
    if not np.isfinite(seconds):
        return "?"
    minutes, secs = divmod(round(seconds), 60)
    hours, minutes = divmod(minutes, 60)
    return f"{hours}:{minutes:02d}:{secs:02d}"


class _ExpertCallback(BaseCallback):
    """After each PPO update: evaluate when due, keep the best model, checkpoint; log progress."""

    def __init__(
        self,
        state: TrainingState,
        checkpoints: Checkpoints,
        evaluate: _Evaluator,
        ppo: PPOConfig,
        best_path: Path,
        progress_interval_s: float,
    ) -> None:
        super().__init__()
        self.state = state
        self.checkpoints = checkpoints
        self.evaluate = evaluate
        self.ppo = ppo
        self.best_path = best_path
        self.progress_interval_s = progress_interval_s
        self._start_step = state.num_timesteps
        self._start_time = time.monotonic()
        self._last_log = self._start_time

    def _on_step(self) -> bool:
        now = time.monotonic()
        if now - self._last_log >= self.progress_interval_s:
            self._last_log = now
            self._log_progress(now)
        return True

    def _log_progress(self, now: float) -> None:
        done = self.num_timesteps - self._start_step
        rate = done / max(now - self._start_time, 1e-9)
        left = self.ppo.total_timesteps - self.num_timesteps
        eta = left / rate if rate > 0 else float("inf")
        log.info(
            "steps %d/%d (%.1f%%), %.0f steps/s, ETA %s",
            self.num_timesteps,
            self.ppo.total_timesteps,
            100 * self.num_timesteps / self.ppo.total_timesteps,
            rate,
            _duration(eta),
        )

    def _on_rollout_start(self) -> None:
        if self.num_timesteps > self.state.num_timesteps:
            self._after_update()

    def _on_training_end(self) -> None:
        if self.num_timesteps > self.state.num_timesteps:
            self._after_update()

    def _after_update(self) -> None:
        self.state.num_timesteps = self.num_timesteps
        last = self.state.evaluations[-1].steps if self.state.evaluations else 0
        if self.num_timesteps - last >= self.ppo.eval_every:
            evaluation = self.evaluate(self.model, self.num_timesteps)
            self.state.evaluations.append(evaluation)
            log.info(
                "eval at %d steps: return %.1f, score %.1f deg",
                evaluation.steps,
                evaluation.mean_return,
                evaluation.mean_score,
            )
            if self.state.best is evaluation:
                with atomic_path(self.best_path) as tmp:
                    self.model.save(tmp)
        self.state.rng = _capture_rng(self.training_env)
        best = self.best_path if self.best_path.is_file() else None
        self.checkpoints.save(self.model, self.state, best)
        self._log_progress(time.monotonic())


def _make_vec_env(object_name: str, physics: PhysicsConfig, ppo: PPOConfig) -> DummyVecEnv:
    factory = functools.partial(monitored_env, object_name, physics, ppo.reward_scale)
    return DummyVecEnv([factory] * ppo.n_envs)


def monitored_env(object_name: str, physics: PhysicsConfig, reward_scale: float) -> gym.Env:
    """Training env: Monitor inside, so logged episode returns stay unscaled."""
    env = Monitor(make_env(object_name, physics))
    if reward_scale == 1.0:
        return env
    return gym.wrappers.TransformReward(env, functools.partial(operator.mul, reward_scale))


def new_model(
    env: DummyVecEnv,
    ppo: PPOConfig,
    seed: int,
    use_sde: bool = False,
    net_arch: Sequence[int] | None = None,
) -> PPO:
    """A blank PPO expert with the config's settings (``use_sde``, ``net_arch``: recipe probes)."""
    policy_kwargs: dict[str, Any] = {"log_std_init": ppo.log_std_init}
    if net_arch is not None:
        policy_kwargs["net_arch"] = list(net_arch)
    return PPO(
        "MlpPolicy",
        env,
        learning_rate=ppo.learning_rate,
        n_steps=ppo.n_steps,
        batch_size=ppo.batch_size,
        n_epochs=ppo.n_epochs,
        gamma=ppo.gamma,
        gae_lambda=ppo.gae_lambda,
        clip_range=ppo.clip_range,
        ent_coef=ppo.ent_coef,
        vf_coef=ppo.vf_coef,
        max_grad_norm=ppo.max_grad_norm,
        use_sde=use_sde,
        policy_kwargs=policy_kwargs,
        seed=seed,
        device="cpu",
        verbose=0,
    )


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


class _Evaluator:
    """Deterministic evaluation on one environment kept for the whole training."""

    def __init__(self, object_name: str, physics: PhysicsConfig, n_episodes: int, seed: int):
        self.env = make_env(object_name, physics)
        self.n_episodes = n_episodes
        self.seed = seed

    def __call__(self, model: PPO, steps: int) -> Evaluation:
        summary = run_episodes(model, self.env, self.n_episodes, self.seed).summary()
        return Evaluation(
            steps, summary["return"], summary["score"], summary["return_std"], summary["score_std"]
        )


def _start_or_resume(
    checkpoints: Checkpoints, env: DummyVecEnv, ppo: PPOConfig, seed: int, best_path: Path
) -> tuple[PPO, TrainingState]:
    """A new model, or the model and state of the newest usable checkpoint."""
    resumed = checkpoints.latest()
    if resumed is None:
        checkpoints.remove()
        checkpoints.directory.mkdir(parents=True)
        return new_model(env, ppo, seed), TrainingState(checkpoints.fingerprint, 0)
    step_dir, state = resumed
    # Loaded without the env, then attached: PPO.load(env=...) would queue a
    # reset seed on it, and the first reset must draw from the restored state.
    model = PPO.load(step_dir / "model.zip", device="cpu")
    model.set_env(env)
    _restore_rng(env, state.rng)
    if (step_dir / "best_model.zip").is_file():
        shutil.copyfile(step_dir / "best_model.zip", best_path)
    return model, state


def train_expert(
    object_name: str,
    seed: int,
    ppo: PPOConfig,
    physics: PhysicsConfig,
    files: ExpertFiles,
    checkpoint_dir: Path,
    provenance: Provenance,
    callback: BaseCallback | None = None,
    progress_interval_s: float = 60.0,
) -> TrainResult:
    """Train (or resume) one PPO expert and write ``files``.

    ``checkpoint_dir`` is reused across attempts of the same job. Its last
    checkpoint is kept after the outputs are written: a job killed before
    Snakemake recorded them as complete resumes there instead of at step 0, and
    the next attempt with other settings replaces it. ``callback`` is an extra
    stable-baselines3 callback (tests use one to interrupt training). The final
    model is always evaluated, so ``final_return`` is its own; ``wall_s`` counts
    this attempt only.
    """
    torch.set_num_threads(1)
    lock = ExpertLock(checkpoint_dir)  # a second job for this expert exits, naming the first
    callback = slice_callback(callback)  # stops after a checkpoint before the job's time limit
    fingerprint = config_hash(
        {
            "config": provenance.config_hash,
            "code": provenance.code_hash,
            "object": object_name,
            "seed": seed,
            "environment": environment(),
        }
    )
    checkpoints = Checkpoints(checkpoint_dir, fingerprint)
    best_path = checkpoint_dir / "best_model.zip"
    env = _make_vec_env(object_name, physics, ppo)
    evaluate = _Evaluator(object_name, physics, ppo.eval_episodes, seed)
    try:
        model, state = _start_or_resume(checkpoints, env, ppo, seed, best_path)
        resumed_from = state.num_timesteps
        log.info(
            "training %s seed %d from step %d to %d",
            object_name,
            seed,
            resumed_from,
            ppo.total_timesteps,
        )
        tracker = _ExpertCallback(state, checkpoints, evaluate, ppo, best_path, progress_interval_s)
        start = time.monotonic()
        if state.num_timesteps < ppo.total_timesteps:
            model.learn(
                total_timesteps=ppo.total_timesteps - state.num_timesteps,
                callback=CallbackList([tracker] if callback is None else [tracker, callback]),
                reset_num_timesteps=False,
            )
        final = state.evaluations[-1] if state.evaluations else None
        if final is None or final.steps != model.num_timesteps:
            final = evaluate(model, model.num_timesteps)
            state.evaluations.append(final)
            if state.best is final:
                with atomic_path(best_path) as tmp:
                    model.save(tmp)
        wall_s = time.monotonic() - start
    finally:
        env.close()
        evaluate.env.close()
        lock.release()

    best = state.best
    assert best is not None  # at least the final evaluation exists
    with atomic_path(files.final_model) as tmp:
        model.save(tmp)
    with atomic_path(files.best_model) as tmp:
        shutil.copyfile(best_path, tmp)
    write_evaluations(files.evaluations, state.evaluations)
    result = TrainResult(
        object_name=object_name,
        seed=seed,
        total_timesteps=int(model.num_timesteps),
        resumed_from_step=resumed_from,
        best_step=best.steps,
        best_return=best.mean_return,
        best_score=best.mean_score,
        final_return=final.mean_return,
        final_score=final.mean_score,
        wall_s=wall_s,
        steps_per_s=(model.num_timesteps - resumed_from) / max(wall_s, 1e-9),
    )
    write_json(files.meta, {"provenance": provenance.to_dict(), "result": asdict(result)})
    log.info(
        "done: best return %.1f (score %.1f deg) at step %d",
        best.mean_return,
        best.mean_score,
        best.steps,
    )
    return result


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
