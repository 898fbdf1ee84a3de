"""Reward and score on synthetic poses: unwrapping across ±pi, signs, both variants."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from cpd.sim.bullet import pybullet
from cpd.sim.reward import (
    UPRIGHT_TILT_DEG,
    paper_reward,
    somogym_reward,
    tilt_deg,
    upright_yaw_step,
    wrap_angle,
    yaw_step,
)
from cpd.sim.scene import ObjectPose


def pose(x=0.0, y=0.0, z=2.3, roll=0.0, pitch=0.0, yaw=0.0) -> ObjectPose:
    return ObjectPose(np.array([x, y, z]), np.array([roll, pitch, yaw]))


@pytest.mark.parametrize(
    "delta, expected",
    [
        (0.1, 0.1),
        (-0.1, -0.1),
        (2 * math.pi - 0.1, -0.1),
        (-2 * math.pi + 0.1, 0.1),
        (math.pi, math.pi),
    ],
)
def test_wrap_angle(delta: float, expected: float) -> None:
    assert wrap_angle(delta) == pytest.approx(expected)


def test_yaw_step_unwraps_across_pi() -> None:
    before = pose(yaw=math.radians(179.0))
    after = pose(yaw=math.radians(-179.0))  # PyBullet wrapped: really 181 degrees
    assert math.degrees(yaw_step(before, after)) == pytest.approx(2.0)
    assert math.degrees(yaw_step(after, before)) == pytest.approx(-2.0)


def test_accumulated_yaw_counts_full_turns() -> None:
    yaws = np.linspace(0.0, 3 * math.pi, 61)  # 540 degrees counter-clockwise
    wrapped = [math.atan2(math.sin(a), math.cos(a)) for a in yaws]
    total = sum(yaw_step(pose(yaw=a), pose(yaw=b)) for a, b in itertools.pairwise(wrapped))
    assert math.degrees(total) == pytest.approx(540.0)


def test_paper_reward_rewards_counter_clockwise_and_penalises_tilt_and_drift() -> None:
    start = pose()
    assert paper_reward(start, pose(yaw=0.01)) == pytest.approx(10.0)
    assert paper_reward(start, pose(yaw=-0.01)) == pytest.approx(-10.0)
    moved = pose(x=0.1, y=-0.2, z=2.5, roll=0.05, pitch=-0.03)
    assert paper_reward(start, moved) == pytest.approx(-(0.1 + 0.2 + 0.05 + 0.03))  # z is free


def test_somogym_reward_penalises_deviation_from_start_including_z() -> None:
    start = pose(z=2.25)
    previous = pose(z=2.3, roll=0.1, yaw=0.2)
    current = pose(x=0.1, z=2.3, roll=0.1, yaw=0.21)
    expected = 1000 * 0.01 - 0.1 - (0.1 + 0.05)
    assert somogym_reward(start, previous, current) == pytest.approx(expected)


def test_tilt_is_the_z_axis_angle_from_the_vertical_and_ignores_yaw() -> None:
    assert tilt_deg(pose(yaw=2.5)) == pytest.approx(0.0, abs=1e-9)
    assert tilt_deg(pose(roll=math.radians(40), yaw=1.0)) == pytest.approx(40.0)
    assert tilt_deg(pose(pitch=math.pi)) == pytest.approx(180.0)
    # The z component of PyBullet's rotation matrix, for a pose tilted both ways.
    cosine = np.array(
        pybullet.getMatrixFromQuaternion(pybullet.getQuaternionFromEuler([0.3, -0.5, 2.0]))
    )[8]
    assert tilt_deg(pose(roll=0.3, pitch=-0.5, yaw=2.0)) == pytest.approx(
        math.degrees(math.acos(cosine))
    )


def test_upright_yaw_step_counts_only_steps_near_the_start_tilt() -> None:
    held = upright_yaw_step(0.0, pose(yaw=0.0), pose(yaw=0.1))
    assert held == pytest.approx(yaw_step(pose(yaw=0.0), pose(yaw=0.1)))
    tipped = math.radians(UPRIGHT_TILT_DEG + 1)
    assert upright_yaw_step(0.0, pose(roll=tipped), pose(roll=tipped, yaw=0.1)) == 0.0
    # Tipping over during the step: its yaw is the tumble's.
    assert upright_yaw_step(0.0, pose(), pose(pitch=tipped, yaw=0.1)) == 0.0
    # An object that rests tilted (the teddy) is upright at its own tilt.
    rest = tilt_deg(pose(roll=tipped))
    assert upright_yaw_step(rest, pose(roll=tipped), pose(roll=tipped, yaw=0.1)) > 0.0
