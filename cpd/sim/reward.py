"""Reward and task score from object poses (pure functions, tested on synthetic poses).

Angles are radians; PyBullet's Euler angles wrap at ±pi, so per-step
differences are wrapped back into (-pi, pi] before they are summed or rewarded.
"""

from __future__ import annotations

import math

import numpy as np

from cpd.sim.scene import ObjectPose

REWARDS = ("paper", "somogym")
YAW_STEP_WEIGHT = 1000.0
#: An object whose tilt changed by more than this since the episode's start is
#: tumbling, not held: its yaw does not count toward the upright score.
UPRIGHT_TILT_DEG = 30.0


def wrap_angle(delta: float) -> float:
    """Map an angle difference to (-pi, pi]: the shortest signed turn."""
    wrapped = math.remainder(delta, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def yaw_step(previous: ObjectPose, current: ObjectPose) -> float:
    """Counter-clockwise yaw turned between two poses, in radians."""
    return wrap_angle(float(current.rpy[2] - previous.rpy[2]))


def tilt_deg(pose: ObjectPose) -> float:
    """Angle between the object's own z axis and the world's, degrees; yaw does not tilt.

    With PyBullet's R = Rz(yaw) Ry(pitch) Rx(roll) the z axis' world z component is
    cos(roll) cos(pitch).
    """
    cosine = math.cos(float(pose.rpy[0])) * math.cos(float(pose.rpy[1]))
    return math.degrees(math.acos(max(-1.0, min(1.0, cosine))))


def upright_yaw_step(start_tilt: float, previous: ObjectPose, current: ObjectPose) -> float:
    """The yaw step if the object is upright at both of its ends, else 0: yaw a tumble cannot earn.

    Upright: its tilt within ``UPRIGHT_TILT_DEG`` of its tilt at the start
    (``start_tilt``, degrees). Measured against the start, not the vertical,
    because the bunny and the teddy rest tilted (the teddy by about 26 degrees).
    """
    change = max(abs(tilt_deg(pose) - start_tilt) for pose in (previous, current))
    return yaw_step(previous, current) if change < UPRIGHT_TILT_DEG else 0.0


def paper_reward(previous: ObjectPose, current: ObjectPose) -> float:
    """The paper's per-step reward: reward yaw progress, penalise tilt and drift.

    R = 1000 dphi - |dpsi| - |dtheta| - |dx| - |dy|, all differences per step.
    """
    d_roll = wrap_angle(float(current.rpy[0] - previous.rpy[0]))
    d_pitch = wrap_angle(float(current.rpy[1] - previous.rpy[1]))
    drift = np.abs(current.position[:2] - previous.position[:2]).sum()
    return YAW_STEP_WEIGHT * yaw_step(previous, current) - abs(d_pitch) - abs(d_roll) - drift


def somogym_reward(start: ObjectPose, previous: ObjectPose, current: ObjectPose) -> float:
    """The authors' code: yaw progress minus deviation of tilt and position from the start."""
    tilt = abs(float(current.rpy[0] - start.rpy[0])) + abs(float(current.rpy[1] - start.rpy[1]))
    drift = np.abs(current.position - start.position).sum()
    return YAW_STEP_WEIGHT * yaw_step(previous, current) - tilt - drift


def check_reward(name: str) -> str:
    if name not in REWARDS:
        raise ValueError(f"unknown reward {name!r}; valid rewards: {', '.join(REWARDS)}")
    return name
