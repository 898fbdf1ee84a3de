"""Open-loop action sequences: a physics yardstick that needs no trained policy.

They measure how much a simulator change (substep, solver iterations) moves the
object, and give a baseline that a trained expert must beat.
"""

from __future__ import annotations

import numpy as np

from cpd.sim.env import EPISODE_STEPS

#: Flex every finger toward the palm (negative axis 0) and adduct it (positive
#: axis 1): the fingers grip and push the object counter-clockwise.
GRIP_AND_TURN = np.array([-0.5, 1.0] * 4, dtype=np.float32)


def constant_grip(steps: int = EPISODE_STEPS) -> np.ndarray:
    """The grip-and-turn action held for the whole episode, shape (steps, 8)."""
    return np.repeat(GRIP_AND_TURN[None], steps, axis=0)


def pulsed_gait(steps: int = EPISODE_STEPS, period: int = 50) -> np.ndarray:
    """Grip harder and release while adducting back and forth, shape (steps, 8).

    Opposite fingers move in antiphase, which tends to regrasp instead of
    saturating at one push.
    """
    phase = 2 * np.pi * np.arange(steps) / period
    actions = np.empty((steps, 8), dtype=np.float32)
    for finger in range(4):
        shift = np.pi * (finger % 2)
        actions[:, 2 * finger] = -0.6 + 0.4 * np.cos(phase + shift)
        actions[:, 2 * finger + 1] = np.sin(phase + shift)
    return actions


SCRIPTS = {"constant_grip": constant_grip, "pulsed_gait": pulsed_gait}
