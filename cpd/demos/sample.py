"""Sampling an expert's stochastic rollouts, with its Gaussian's mean and log-std per step."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.distributions import (
    DiagGaussianDistribution,
    SquashedDiagGaussianDistribution,
)
from stable_baselines3.common.policies import ActorCriticPolicy

from cpd.demos.format import Demonstrations

logger = logging.getLogger(__name__)


def sample_demos(
    policy: ActorCriticPolicy,
    make_env: Callable[[], gym.Env],
    n_episodes: int,
    seed: int,
    *,
    object_name: str,
    log_every: int | None = None,
) -> Demonstrations:
    """Roll out ``policy`` with stochastic actions for ``n_episodes`` episodes.

    Episode ``i`` is reset with seed ``seed + i``; Gaussian noise comes from a
    torch generator seeded with ``seed``, so equal inputs give identical arrays
    and the global torch RNG is untouched. ``actions`` stores the raw Gaussian
    sample (what ``action_mean``/``action_log_std`` give a likelihood to); the env
    executes it clipped to the action space, as SB3 does. The episode score is
    ``info["score"]`` (degrees) at the last step. ``log_every`` episodes (default:
    a tenth of them) a progress line is logged.
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be at least 1, got {n_episodes}")
    log_every = max(1, n_episodes // 10) if log_every is None else log_every
    generator = torch.Generator(device="cpu").manual_seed(seed)
    policy.set_training_mode(False)
    steps: dict[str, list[np.ndarray]] = {
        "obs": [],
        "actions": [],
        "action_mean": [],
        "action_log_std": [],
    }
    rewards: list[float] = []
    episode: list[int] = []
    episode_return = np.zeros(n_episodes, dtype=np.float64)
    episode_score = np.zeros(n_episodes, dtype=np.float64)
    env = make_env()
    try:
        if not isinstance(env.action_space, gym.spaces.Box):
            raise TypeError(f"sample_demos needs a Box action space, got {env.action_space}")
        low, high = env.action_space.low, env.action_space.high
        start = time.monotonic()
        for i in range(n_episodes):
            obs, _ = env.reset(seed=seed + i)
            done = False
            while not done:
                mean, log_std = _gaussian(policy, obs)
                noise = torch.randn(mean.shape, generator=generator, dtype=torch.float32)
                action = (mean + np.exp(log_std) * noise.numpy()).astype(np.float32)
                obs_next, reward, terminated, truncated, info = env.step(np.clip(action, low, high))
                steps["obs"].append(np.asarray(obs, dtype=np.float32))
                steps["actions"].append(action)
                steps["action_mean"].append(mean)
                steps["action_log_std"].append(log_std)
                rewards.append(float(reward))
                episode.append(i)
                episode_return[i] += float(reward)
                obs = obs_next
                done = terminated or truncated
            if "score" not in info:
                raise KeyError(f"env of {object_name!r} gave no info['score'] at episode end")
            episode_score[i] = float(info["score"])
            if (i + 1) % log_every == 0 or i + 1 == n_episodes:
                _log_progress(object_name, i + 1, n_episodes, time.monotonic() - start)
    finally:
        env.close()
    return Demonstrations(
        object_name=object_name,
        obs=np.stack(steps["obs"]),
        actions=np.stack(steps["actions"]),
        action_mean=np.stack(steps["action_mean"]),
        action_log_std=np.stack(steps["action_log_std"]),
        rewards=np.asarray(rewards, dtype=np.float32),
        episode=np.asarray(episode, dtype=np.int64),
        episode_return=episode_return,
        episode_score=episode_score,
    )


def _gaussian(policy: ActorCriticPolicy, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The policy's action mean and log-std for one observation, each (act_dim,) float32."""
    obs_tensor, _ = policy.obs_to_tensor(obs)
    with torch.no_grad():
        dist = policy.get_distribution(obs_tensor)
    if not isinstance(dist, DiagGaussianDistribution) or isinstance(
        dist, SquashedDiagGaussianDistribution
    ):
        raise TypeError(f"sample_demos needs a diagonal Gaussian policy, got {type(dist).__name__}")
    normal = dist.distribution
    mean = normal.loc.cpu().numpy().reshape(-1).astype(np.float32)
    log_std = torch.log(normal.scale).cpu().numpy().reshape(-1).astype(np.float32)
    return mean, log_std


def _log_progress(object_name: str, done: int, total: int, elapsed_s: float) -> None:
    rate = done / elapsed_s if elapsed_s > 0 else float("inf")
    eta_s = (total - done) / rate if rate > 0 else float("inf")
    logger.info(
        "demos %s: %d/%d episodes, %.2f episodes/s, ETA %.0f s",
        object_name,
        done,
        total,
        rate,
        eta_s,
    )
