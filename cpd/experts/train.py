"""Training one PPO expert, with evaluation and resumable checkpoints.

One expert is one (object, seed) pair trained with stable-baselines3 PPO
(``MlpPolicy`` defaults: separate [64, 64] tanh networks). After every PPO
update the policy may be evaluated (every ``eval_every`` steps, deterministic
actions) and a checkpoint is written, so a killed job that is started again
continues from its last update instead of from step 0.

Resuming restores the model, optimiser, step counters, evaluation history and
the Python, NumPy, torch and environment random states; each environment
resets from the state that began its current episode (a reset depends on
nothing that ran before it) and steps that episode's actions again, so a
resumed run matches an uninterrupted one exactly, mid-episode too (an object
that left the hand early, ``n_steps`` not a multiple of 100).
"""

from __future__ import annotations

import functools
import logging
import operator
import shutil
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv

from cpd.attempts import ExpertLock, slice_callback
from cpd.config import PhysicsConfig, PPOConfig
from cpd.experts.checkpoints import (
    Checkpoints,
    Evaluation,
    TrainingState,
    capture_rng,
    replay_episodes,
    restore_rng,
    write_evaluations,
)
from cpd.experts.gait import Gait
from cpd.experts.residual import ResidualGaitPolicy, residual_policy_kwargs
from cpd.experts.top import TopModels
from cpd.sim.evaluate import make_env, run_episodes
from cpd.store.codehash import environment
from cpd.store.models import save_model
from cpd.store.provenance import Provenance, atomic_path, config_hash, write_json

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class ExpertFiles:
    """The outputs of one expert training job."""

    best_model: Path
    final_model: Path
    evaluations: Path
    meta: Path
    timing: Path  # wall time and rate: apart from meta.json, which selection hashes
    top_models: Path  # the k best by training evaluation, for selection to re-score


@dataclass(frozen=True)
class TrainResult:
    """Summary of a finished expert training, written to ``meta.json``.

    Except ``resumed_from_step``, which is this attempt's (``timing.json``): a
    resumed or repeated training writes the same ``meta.json`` bytes.
    """

    object_name: str
    seed: int
    total_timesteps: int
    resumed_from_step: int
    best_step: int
    best_return: float
    best_score: float  # degrees
    final_return: float
    final_score: float  # degrees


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
        top: TopModels,
        progress_interval_s: float,
    ) -> None:
        super().__init__()
        self.state = state
        self.checkpoints = checkpoints
        self.evaluate = evaluate
        self.ppo = ppo
        self.top = top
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
            self.top.offer(self.model, evaluation, self.state.evaluations)
        self.state.rng = capture_rng(self.training_env)
        self.checkpoints.save(self.model, self.state, self.top.directory)
        self._log_progress(time.monotonic())


def make_vec_env(object_name: str, physics: PhysicsConfig, ppo: PPOConfig) -> DummyVecEnv:
    """The training envs of an expert job: ``ppo.n_envs`` monitored envs in one process."""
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
    residual: Residual | None = None,
) -> PPO:
    """A blank PPO expert with the config's settings (``use_sde``, ``net_arch``: recipe probes).

    With ``residual``, the policy is a :class:`ResidualGaitPolicy` over its gait.
    """
    policy_kwargs: dict[str, Any] = {"log_std_init": ppo.log_std_init}
    policy: str | type = "MlpPolicy"
    if net_arch is not None:
        policy_kwargs["net_arch"] = list(net_arch)
    if residual is not None:
        obs_dim = int(env.observation_space.shape[0])
        policy = ResidualGaitPolicy
        policy_kwargs |= residual_policy_kwargs(
            residual.gait, residual.gait_clock, obs_dim, residual.scale, ppo.log_std_init
        )
    return PPO(
        policy,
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


@dataclass(frozen=True)
class Residual:
    """What makes an expert a residual over a gait (``expert_method: gait_residual``)."""

    gait: Gait
    gait_clock: tuple[int, ...]  # the observation's clock periods (physics.gait_clock)
    scale: float  # gait.residual_scale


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
    checkpoints: Checkpoints,
    env: DummyVecEnv,
    ppo: PPOConfig,
    seed: int,
    top: TopModels,
    residual: Residual | None,
) -> tuple[PPO, TrainingState]:
    """A new model, or the model and state of the newest usable checkpoint."""
    resumed = checkpoints.latest()
    if resumed is None:
        checkpoints.remove()
        checkpoints.directory.mkdir(parents=True)
        model = new_model(env, ppo, seed, residual=residual)
        return model, TrainingState(checkpoints.fingerprint, 0)
    step_dir, state = resumed
    # Loaded without the env, then attached: PPO.load(env=...) would queue a
    # reset seed on it, and the replay's reset must draw from the restored state.
    model = PPO.load(step_dir / "model.zip", device="cpu")
    model.set_env(env)
    restore_rng(env, state.rng)
    # SB3's rollout state: set, its learn() starts from it instead of resetting.
    model._last_obs, model._last_episode_starts = replay_episodes(env, state.rng)
    top.restore(step_dir / "top")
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
    residual: Residual | None = None,
    top_k: int = 1,
) -> TrainResult:
    """Train (or resume) one PPO expert and write ``files``.

    With ``residual``, PPO trains a residual over its gait (``cpd.experts.residual``);
    the gait's hash is part of the checkpoints' fingerprint (through ``provenance``'s inputs).
    The ``top_k`` best models by training evaluation are kept (``files.top_models``) for
    selection to re-score on starts of its own; ``files.best_model`` is the first of them.

    ``checkpoint_dir`` is reused across attempts of the same job. Its last
    checkpoint is kept after the outputs are written: a job killed before
    Snakemake recorded them as complete resumes there instead of at step 0, and
    the next attempt with other settings replaces it. ``callback`` is an extra
    stable-baselines3 callback (tests use one to interrupt training). The final
    model is always evaluated, so ``final_return`` is its own. ``timing.json``
    holds the attempt's wall time and rate (this attempt only), apart from
    ``meta.json``, which selection reads and hashes: equal training, equal bytes.
    """
    torch.set_num_threads(1)
    # A second job for this expert waits here, then resumes from the first's checkpoint;
    # the lock is held until the outputs are written, so it never sees them half done.
    with ExpertLock(checkpoint_dir):
        callback = slice_callback(callback)  # stops after a checkpoint before the job's time limit
        fingerprint = config_hash(
            {
                "config": provenance.config_hash,
                "code": provenance.code_hash,
                "object": object_name,
                "seed": seed,
                "inputs": sorted(provenance.inputs.values()),
                "environment": environment(),
            }
        )
        checkpoints = Checkpoints(checkpoint_dir, fingerprint)
        top = TopModels(checkpoint_dir / "top", top_k)
        env = make_vec_env(object_name, physics, ppo)
        evaluate = _Evaluator(object_name, physics, ppo.eval_episodes, seed)
        try:
            model, state = _start_or_resume(checkpoints, env, ppo, seed, top, residual)
            resumed_from = state.num_timesteps
            if residual is not None and not state.evaluations:
                # The untrained residual is (nearly) the gait: the expert never ends below it.
                state.evaluations.append(evaluate(model, 0))
                top.offer(model, state.evaluations[-1], state.evaluations)
            log.info(
                "training %s seed %d from step %d to %d",
                object_name,
                seed,
                resumed_from,
                ppo.total_timesteps,
            )
            tracker = _ExpertCallback(state, checkpoints, evaluate, ppo, top, progress_interval_s)
            start = time.monotonic()
            if state.num_timesteps < ppo.total_timesteps:
                # A logger of our own: SB3's default makes an empty /tmp/SB3-* folder per job.
                model.set_logger(Logger(folder=None, output_formats=[]))
                model.learn(
                    total_timesteps=ppo.total_timesteps - state.num_timesteps,
                    callback=CallbackList([tracker] if callback is None else [tracker, callback]),
                    reset_num_timesteps=False,
                )
            final = state.evaluations[-1] if state.evaluations else None
            if final is None or final.steps != model.num_timesteps:
                final = evaluate(model, model.num_timesteps)
                state.evaluations.append(final)
                top.offer(model, final, state.evaluations)
            wall_s = time.monotonic() - start
        finally:
            env.close()
            evaluate.env.close()

        best = state.best
        assert best is not None  # at least the final evaluation exists
        save_model(model, files.final_model)
        with atomic_path(files.best_model) as tmp:
            shutil.copyfile(top.path(best.steps), tmp)
        top.write_archive(files.top_models, state.evaluations)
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
        )
        summary = {k: v for k, v in asdict(result).items() if k != "resumed_from_step"}
        write_json(files.meta, {"provenance": provenance.to_dict(), "result": summary})
        steps_per_s = (model.num_timesteps - resumed_from) / max(wall_s, 1e-9)
        write_json(
            files.timing,
            {"wall_s": wall_s, "steps_per_s": steps_per_s, "resumed_from_step": resumed_from},
        )
        log.info(
            "done: best return %.1f (score %.1f deg) at step %d",
            best.mean_return,
            best.mean_score,
            best.steps,
        )
        return result
