"""The simulated inverted soft hand (SoMo-style fingers on PyBullet).

Importing this package registers ``cpd/InHandRotation-v0`` with Gymnasium.
"""

import gymnasium as gym

from cpd.sim.env import EPISODE_STEPS, InHandRotationEnv
from cpd.sim.objects import CATALOG, OBJECT_NAMES, get_object

ENV_ID = "cpd/InHandRotation-v0"

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="cpd.sim.env:InHandRotationEnv",
        max_episode_steps=EPISODE_STEPS,
    )

__all__ = ["CATALOG", "ENV_ID", "EPISODE_STEPS", "OBJECT_NAMES", "InHandRotationEnv", "get_object"]
