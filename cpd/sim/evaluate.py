"""Rolling out a policy on the hand: environments, episode statistics, score matrices.

Experts during training, students after each experience and the final tables
all go through :func:`evaluate_policy`, so every number in the paper's tables is
measured the same way: deterministic actions, episode ``i`` reset with a seed
derived from ``(seed, i)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from cpd.config import PhysicsConfig
from cpd.sim import ENV_ID


class Policy(Protocol):
    """Anything with stable-baselines3's ``predict`` (an SB3 model or policy)."""

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]: ...


def make_env(object_name: str, physics: PhysicsConfig) -> gym.Env:
    """The in-hand rotation task for one object, time-limited to 100 steps."""
    return gym.make(ENV_ID, object=object_name, **physics.env_kwargs())


def episode_seeds(seed: int, n_episodes: int) -> list[int]:
    """Reset seeds of ``n_episodes`` evaluation episodes, a stream apart from training seeds.

    Training environments are seeded ``seed, seed + 1, ...`` by stable-baselines3;
    these come from a :class:`numpy.random.SeedSequence` so they never coincide.
    """
    state = np.random.SeedSequence(entropy=seed, spawn_key=(1,)).generate_state(n_episodes)
    return [int(s) for s in state]


@dataclass(frozen=True)
class EpisodeStats:
    """Per-episode results of a batch of rollouts; ``scores`` in degrees."""

    returns: np.ndarray  # (n_episodes,) float64
    scores: np.ndarray  # (n_episodes,) float64, accumulated yaw in degrees
    lengths: np.ndarray  # (n_episodes,) int64, steps
    upright_scores: np.ndarray  # (n_episodes,) float64, yaw while upright (reward.UPRIGHT_TILT_DEG)

    @property
    def mean_return(self) -> float:
        return float(np.mean(self.returns))

    @property
    def mean_score(self) -> float:
        return float(np.mean(self.scores))

    @property
    def in_hand_scores(self) -> np.ndarray:
        """Per episode min(score, upright score): yaw earned held upright, and never more than
        the episode turned (yaw turned back while tilted counts against it)."""
        return np.minimum(self.scores, self.upright_scores)

    def summary(self) -> dict[str, float]:
        """Means and standard deviations, for logs and CSV rows."""
        return {
            "return": self.mean_return,
            "return_std": float(np.std(self.returns)),
            "score": self.mean_score,
            "score_std": float(np.std(self.scores)),
            "length": float(np.mean(self.lengths)),
            "upright_score": float(np.mean(self.upright_scores)),
        }


def run_episodes(
    policy: Policy, env: gym.Env, n_episodes: int, seed: int, deterministic: bool = True
) -> EpisodeStats:
    """Roll ``policy`` out for ``n_episodes`` full episodes on ``env``.

    The score of an episode is ``info["score"]`` after its last step, its
    upright score ``info["upright_score"]``.
    """
    returns, scores, lengths, upright = [], [], [], []
    for episode_seed in episode_seeds(seed, n_episodes):
        obs, _ = env.reset(seed=episode_seed)
        total, steps, done, info = 0.0, 0, False, {}
        while not done:
            action, _ = policy.predict(obs, deterministic=deterministic)
            obs, reward, terminated, truncated, info = env.step(np.asarray(action, np.float32))
            total += float(reward)
            steps += 1
            done = terminated or truncated
        returns.append(total)
        scores.append(float(info["score"]))
        upright.append(float(info["upright_score"]))
        lengths.append(steps)
    return EpisodeStats(
        returns=np.asarray(returns, np.float64),
        scores=np.asarray(scores, np.float64),
        lengths=np.asarray(lengths, np.int64),
        upright_scores=np.asarray(upright, np.float64),
    )


def evaluate_policy(
    policy: Policy, object_name: str, physics: PhysicsConfig, n_episodes: int, seed: int
) -> EpisodeStats:
    """Deterministic rollouts of ``policy`` on ``object_name`` in a fresh environment."""
    env = make_env(object_name, physics)
    try:
        return run_episodes(policy, env, n_episodes, seed, deterministic=True)
    finally:
        env.close()


def evaluate_on_objects(
    policy: Policy, objects: Sequence[str], physics: PhysicsConfig, n_episodes: int, seed: int
) -> dict[str, EpisodeStats]:
    """One row of a score matrix: ``policy`` evaluated on every object of the stream."""
    return {name: evaluate_policy(policy, name, physics, n_episodes, seed) for name in objects}
