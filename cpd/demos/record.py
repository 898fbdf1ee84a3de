"""One expert's demonstration in memory: transitions flattened over episodes.

Apart from the HDF5 format (``cpd.demos.format``) so that code that only handles the
record (the memory strategies) imports numpy and nothing of h5py.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Demonstrations:
    """All transitions of one expert's demonstration, flattened over episodes.

    Arrays are indexed by transition; ``episode`` maps each transition to its
    episode, whose return and task score live in ``episode_return`` and
    ``episode_score`` (degrees).
    """

    object_name: str
    obs: np.ndarray  # (n_transitions, obs_dim) float32
    actions: np.ndarray  # (n_transitions, act_dim) float32, the sampled expert action
    action_mean: np.ndarray  # (n_transitions, act_dim) float32, expert Gaussian mean
    action_log_std: np.ndarray  # (n_transitions, act_dim) float32, expert Gaussian log-std
    rewards: np.ndarray  # (n_transitions,) float32
    episode: np.ndarray  # (n_transitions,) int64, episode index in [0, n_episodes)
    episode_return: np.ndarray  # (n_episodes,) float64
    episode_score: np.ndarray  # (n_episodes,) float64, final yaw in degrees

    @property
    def n_transitions(self) -> int:
        return int(self.obs.shape[0])

    @property
    def n_episodes(self) -> int:
        return int(self.episode_return.shape[0])

    @property
    def episode_length(self) -> np.ndarray:
        """Transitions per episode, shape (n_episodes,) int64."""
        return np.bincount(self.episode, minlength=self.n_episodes).astype(np.int64)

    @property
    def episode_end(self) -> np.ndarray:
        """True at the last transition of each episode, shape (n_transitions,) bool."""
        end = np.zeros(self.n_transitions, dtype=bool)
        end[np.cumsum(self.episode_length) - 1] = True
        return end

    def step_flags(self, max_episode_steps: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Gymnasium's (terminated, truncated) per transition, derived from episode ends.

        The record keeps no end reason, so it is inferred: an episode that reached
        ``max_episode_steps`` (default: the longest episode here) was truncated by
        the time limit, a shorter one terminated. Both arrays are (n_transitions,)
        bool and False except at episode ends.
        """
        lengths = self.episode_length
        horizon = int(lengths.max()) if max_episode_steps is None else max_episode_steps
        end = self.episode_end
        truncated_episode = lengths >= horizon
        truncated = np.zeros(self.n_transitions, dtype=bool)
        truncated[end] = truncated_episode
        terminated = np.zeros(self.n_transitions, dtype=bool)
        terminated[end] = ~truncated_episode
        return terminated, truncated
