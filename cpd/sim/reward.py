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
#: An object whose own z axis is tilted further than this from its start is
#: tumbling, not held: its yaw does not count toward the upright score.
UPRIGHT_TILT_DEG = 30.0


def wrap_angle(delta: float) -> float:
    """Map an angle difference to (-pi, pi]: the shortest signed turn."""
    wrapped = math.remainder(delta, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def yaw_step(previous: ObjectPose, current: ObjectPose) -> float:
    """Counter-clockwise yaw turned between two poses, in radians."""
    return wrap_angle(float(current.rpy[2] - previous.rpy[2]))


def up_axis(pose: ObjectPose) -> np.ndarray:
    """The object's own z axis in world coordinates (PyBullet's R = Rz(yaw) Ry(pitch) Rx(roll))."""
    roll, pitch, yaw = (float(angle) for angle in pose.rpy)
    return np.array(
        [
            math.cos(yaw) * math.sin(pitch) * math.cos(roll) + math.sin(yaw) * math.sin(roll),
            math.sin(yaw) * math.sin(pitch) * math.cos(roll) - math.cos(yaw) * math.sin(roll),
            math.cos(pitch) * math.cos(roll),
        ]
    )


def tilt_deg(start_axis: np.ndarray, pose: ObjectPose) -> float:
    """Angle between the object's z axis now and at the episode's start, degrees."""
    cosine = float(np.clip(up_axis(pose) @ start_axis, -1.0, 1.0))
    return math.degrees(math.acos(cosine))


def upright_yaw_step(start_axis: np.ndarray, previous: ObjectPose, current: ObjectPose) -> float:
    """The yaw step if the object is upright at both of its ends, else 0: yaw a tumble cannot earn.

    Upright means tilted less than ``UPRIGHT_TILT_DEG`` from how it started.
    """
    tilted = max(tilt_deg(start_axis, previous), tilt_deg(start_axis, current))
    return yaw_step(previous, current) if tilted < UPRIGHT_TILT_DEG else 0.0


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
