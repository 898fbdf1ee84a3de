"""The student: a blank PPO agent with the experts' architecture, built without the simulator.

The student is a stable-baselines3 ``PPO`` with the default ``MlpPolicy`` (separate
[64, 64] tanh actor and critic, state-independent log-std initialised to 0), exactly what
the experts are, so a distilled student is evaluated and saved like any expert. Only the
actor (feature extractor, ``mlp_extractor.policy_net``, ``action_net``, ``log_std``) is
distilled; the critic keeps its initial weights.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.preprocessing import preprocess_obs

from cpd.store.models import save_model


class _SpacesOnlyEnv(gym.Env):
    """An environment that only declares its spaces: SB3 needs one to build a PPO agent.

    Distillation never steps it; doing so is a bug, so both calls raise.
    """

    def __init__(self, observation_space: gym.spaces.Box, action_space: gym.spaces.Box):
        self.observation_space = observation_space
        self.action_space = action_space

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        raise RuntimeError("the student's placeholder env has no dynamics; use cpd.sim to roll out")

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        raise RuntimeError("the student's placeholder env has no dynamics; use cpd.sim to roll out")


def make_student(observation_space: gym.spaces.Box, action_space: gym.spaces.Box, seed: int) -> PPO:
    """A blank PPO student for these spaces, its weights drawn from ``seed``.

    Like any SB3 model built with a seed, this seeds the global ``random``, numpy and torch
    generators.
    """
    if not isinstance(observation_space, gym.spaces.Box) or not isinstance(
        action_space, gym.spaces.Box
    ):
        raise ValueError(
            "the student needs Box observation and action spaces, got "
            f"{observation_space!r} and {action_space!r}"
        )
    env = _SpacesOnlyEnv(observation_space, action_space)
    return PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0)


def actor_parameters(policy: ActorCriticPolicy) -> list[torch.nn.Parameter]:
    """The parameters that shape the policy's action distribution (not the critic's)."""
    modules = [policy.pi_features_extractor, policy.mlp_extractor.policy_net, policy.action_net]
    return [p for module in modules for p in module.parameters()] + [policy.log_std]


def policy_gaussian(
    policy: ActorCriticPolicy, obs: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and log-std, each (B, A), of the policy's Gaussian for observations (B, obs_dim).

    This is the path ``PPO.predict`` takes (``ActorCriticPolicy.get_distribution``), spelled
    out so that gradients reach exactly the weights used at evaluation. The deterministic
    action is this mean, clipped to the action space.
    """
    preprocessed = preprocess_obs(
        obs, policy.observation_space, normalize_images=policy.normalize_images
    )
    features = policy.pi_features_extractor(preprocessed)
    latent_pi = policy.mlp_extractor.forward_actor(features)
    mean = policy.action_net(latent_pi)
    return mean, policy.log_std.expand_as(mean)


class DeterministicActor:
    """A PPO policy's deterministic action, its Gaussian's mean clipped to the action space:
    the operations of ``PPO.predict(obs, deterministic=True)`` on one observation, so the
    same actions bit for bit, without its per-call checks and conversions (0.86 ms a call,
    a tenth of an evaluation step; ``benchmarks/continual_profile.py``)."""

    def __init__(self, model: PPO) -> None:
        self.policy = model.policy
        space = self.policy.action_space
        self._shape, self._low, self._high = space.shape, space.low, space.high

    def predict(
        self,
        observation: np.ndarray,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        if not deterministic:
            raise ValueError("DeterministicActor gives the deterministic action only")
        obs = torch.as_tensor(np.asarray(observation)).reshape(1, -1)
        with torch.no_grad():
            mean, _ = policy_gaussian(self.policy, obs)
        return np.clip(mean.numpy().reshape(self._shape), self._low, self._high), None


def save_student(model: PPO, path: str | Path) -> Path:
    """Write the student where ``stable_baselines3.PPO.load(path)`` reads it back.

    ``path`` must end in ``.zip`` (SB3 would otherwise append it silently); returns it.
    """
    path = Path(path)
    if path.suffix != ".zip":
        raise ValueError(f"student path {path} must end in .zip, the format PPO.load reads")
    save_model(model, path)
    return path
