"""Gymnasium environment: rotate an object in the inverted soft hand.

One action (8 axis torques in [-1, 1], scaled by 65) is held for 0.01 s of
physics, during which the applied torque ramps toward its target at 130/s.
Every reset starts from an empty world, so an episode depends only on (object,
physics settings, reset seed, actions), never on the episodes before it. Two
reset modes: ``"settle"`` (default) rebuilds the scene and settles it for
0.5 s, exactly the authors' reset (equal to their code's rollouts to 1e-6 deg,
tests/fixtures/oracle_rollouts.json); ``"snapshot"`` settles once per
environment and restores that state into a rebuilt world, ~0.02 s per reset
instead of half an episode of physics, at the price of rollouts that leave the
authors' after a few steps for some objects. The optional start-pose noise is
applied after the reset, drawn from the reset seed.
"""

from __future__ import annotations

import copy
import math
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from cpd.sim.objects import OBJECT_NAMES, get_object
from cpd.sim.reward import (
    check_reward,
    paper_reward,
    somogym_reward,
    tilt_deg,
    upright_yaw_step,
    yaw_step,
)
from cpd.sim.scene import N_FINGERS, OBJECT_SPAWN, ObjectPose, Scene

ACTION_TIME = 0.01  # seconds one action is held
SETTLE_TIME = 0.5  # seconds of zero action before an episode
TORQUE_SCALE = 65.0  # torque per unit action (world scale)
TORQUE_RATE = 130.0  # torque units per second
EPISODE_STEPS = 100
LEAVE_DISTANCE = 5.0  # the episode ends when the object is this far from its start
RESET_MODES = ("settle", "snapshot")
# init_noise = 1 perturbs the start yaw by up to +-1 rad and x, y by up to +-0.1.
NOISE_POSITION_PER_UNIT = 0.1


def _observation_layout(n_joints: int) -> dict[str, slice]:
    sizes = {
        "object_id": len(OBJECT_NAMES),
        "object_position": 3,
        "object_rpy": 3,
        "object_velocity": 3,
        "finger_link_positions": N_FINGERS * n_joints * 3,
        "finger_link_velocities": N_FINGERS * n_joints * 3,
        "applied_torques": 2 * N_FINGERS,
    }
    layout, start = {}, 0
    for name, size in sizes.items():
        layout[name] = slice(start, start + size)
        start += size
    return layout


class InHandRotationEnv(gym.Env):
    """Rotate ``object`` counter-clockwise about z; ``info["score"]`` is the yaw in degrees.

    Out-of-range actions are rejected (``ValueError``), not clipped: a policy
    that emits them has a bug worth seeing. Stable-baselines3 clips its own
    actions to the space before stepping. ``visual_shapes`` keeps PyBullet's
    renderer, which gives the bodies their visual shapes
    (``getVisualShapeData``): only a recording needs them, they cost most of a
    reset and change no dynamics.

    ``gait_periods`` (env steps) appends a gait clock to the observation, after
    the 262 values of the layout: ``sin(2 pi t / T), cos(2 pi t / T)`` for each
    period ``T``, ``t`` the steps since reset. A feed-forward policy cannot
    count steps, so without it a periodic regrasping cycle must be read off
    the fingers' state; the clock makes the phase explicit. Empty (default):
    the observation is exactly the layout's.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        object: str = "cube",
        bullet_time_step: float = 0.0004,
        init_noise: float = 0.0,
        reward: str = "paper",
        solver_iterations: int | None = None,
        reset_mode: str = "settle",
        visual_shapes: bool = False,
        gait_periods: tuple[int, ...] = (),
    ) -> None:
        spec = get_object(object)
        if reset_mode not in RESET_MODES:
            raise ValueError(f"unknown reset_mode {reset_mode!r}; valid: {', '.join(RESET_MODES)}")
        self.reset_mode = reset_mode
        self.reward_name = check_reward(reward)
        if not bullet_time_step > 0:
            raise ValueError(f"bullet_time_step must be positive, got {bullet_time_step}")
        if not init_noise >= 0:
            raise ValueError(f"init_noise must be >= 0, got {init_noise}")
        self.object_name = object
        self.init_noise = float(init_noise)
        self.n_substeps = round(ACTION_TIME / bullet_time_step)
        if not math.isclose(self.n_substeps * bullet_time_step, ACTION_TIME, rel_tol=1e-9):
            raise ValueError(f"bullet_time_step {bullet_time_step} must divide {ACTION_TIME} s")
        if any(int(period) != period or period < 1 for period in gait_periods):
            raise ValueError(f"gait_periods must be positive integers, got {gait_periods}")
        self.gait_periods = tuple(int(period) for period in gait_periods)
        if solver_iterations is not None and solver_iterations < 1:
            raise ValueError(f"solver_iterations must be >= 1, got {solver_iterations}")
        self.scene = Scene(
            spec, bullet_time_step, solver_iterations=solver_iterations, visuals=visual_shapes
        )
        self.client_id = self.scene.client
        n_joints = len(self.scene.joint_indices)
        self.observation_layout = _observation_layout(n_joints)
        obs_size = self.observation_layout["applied_torques"].stop
        if self.gait_periods:
            self.observation_layout["gait_clock"] = slice(
                obs_size, obs_size + 2 * len(self.gait_periods)
            )
            obs_size += 2 * len(self.gait_periods)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_size,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2 * N_FINGERS,), np.float32)
        self._one_hot = np.zeros(len(OBJECT_NAMES))
        if not spec.unseen:  # an unseen object is none of the stream's
            self._one_hot[OBJECT_NAMES.index(spec.identity)] = 1.0
        # Ramp limit per substep, cumulative within one action: rate * dt * (j + 1).
        self._ramp = (TORQUE_RATE * bullet_time_step) * np.arange(1, self.n_substeps + 1)[:, None]
        self._settled = False
        self._reset_rng_state: dict[str, Any] = {}
        self._settled_links: tuple[np.ndarray, np.ndarray] | None = None
        self._torque = np.zeros(2 * N_FINGERS)
        self._start = self._pose = ObjectPose(np.array(OBJECT_SPAWN), np.zeros(3))
        self._start_tilt = 0.0
        self._yaw = self._upright_yaw = 0.0
        self._steps = 0
        self._episode_actions: list[np.ndarray] = []

    # -- physics --------------------------------------------------------------------

    def _apply(self, action: np.ndarray) -> None:
        """Hold ``action`` for one action period, ramping the applied torque."""
        delta = action * TORQUE_SCALE - self._torque
        torques = self._torque + np.sign(delta) * np.minimum(self._ramp, np.abs(delta))
        self.scene.advance(torques)
        self._torque = torques[-1]

    def _settle(self) -> None:
        self._torque = np.zeros(2 * N_FINGERS)
        zero = np.zeros(2 * N_FINGERS)
        for _ in range(round(SETTLE_TIME / ACTION_TIME)):
            self._apply(zero)
        # Restored link frames stay stale until the next step, so the reset
        # observation reuses the links read right after settling.
        self._settled_links = self.scene.finger_links()
        self._settled = True

    # -- gymnasium API --------------------------------------------------------------

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        self._reset_rng_state = copy.deepcopy(self.np_random.bit_generator.state)
        if self.reset_mode == "settle":
            if self._settled:  # the first reset finds the world just built
                self.scene.rebuild()
            self._settle()
        else:
            if not self._settled:
                self._settle()
                self.scene.snapshot()
            self.scene.restore()
        self._torque = np.zeros(2 * N_FINGERS)
        start = ObjectPose(np.array(OBJECT_SPAWN), np.zeros(3))
        if self.init_noise > 0:
            settled = self.scene.object_pose()
            noise = self.np_random.uniform(-1.0, 1.0, size=3) * self.init_noise
            position = settled.position.copy()
            position[:2] += noise[:2] * NOISE_POSITION_PER_UNIT
            rpy = settled.rpy.copy()
            rpy[2] += noise[2]
            self.scene.set_object_pose(position, rpy)
            start = ObjectPose(start.position + np.r_[noise[:2] * NOISE_POSITION_PER_UNIT, 0], rpy)
        self._start = start
        self._pose = self.scene.object_pose()
        self._start_tilt = tilt_deg(self._pose)
        self._yaw = self._upright_yaw = 0.0
        self._steps = 0
        self._episode_actions = []
        return self._observation(self._settled_links), {"score": 0.0, "upright_score": 0.0}

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._settled:
            raise RuntimeError("call reset() before step()")
        action = self._check_action(action)
        self._episode_actions.append(action)
        self._apply(action)
        previous, self._pose = self._pose, self.scene.object_pose()
        self._yaw += yaw_step(previous, self._pose)
        self._upright_yaw += upright_yaw_step(self._start_tilt, previous, self._pose)
        if self.reward_name == "paper":
            reward = paper_reward(previous, self._pose)
        else:
            reward = somogym_reward(self._start, previous, self._pose)
        self._steps += 1
        distance = float(np.linalg.norm(self._pose.position - self._start.position))
        terminated = distance >= LEAVE_DISTANCE
        info = {"score": self.score_deg, "upright_score": self.upright_score_deg}
        return self._observation(), float(reward), terminated, False, info

    def close(self) -> None:
        self.scene.close()

    # -- helpers --------------------------------------------------------------------

    def _check_action(self, action: np.ndarray) -> np.ndarray:
        """Validate an action; compute in float64 from its float32 value (as SB3 sends)."""
        array = np.asarray(action)
        if array.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {array.shape}")
        array = array.astype(np.float32).astype(np.float64)
        if not np.all(np.isfinite(array)):
            raise ValueError(f"action contains NaN or inf: {array}")
        if np.any(np.abs(array) > 1.0):
            raise ValueError(f"action outside [-1, 1]: {array}")
        return array

    def _observation(self, links: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        positions, velocities = links if links is not None else self.scene.finger_links()
        pose = self._pose
        parts = (
            self._one_hot,
            pose.position,
            pose.rpy,
            self.scene.object_velocity(),
            positions.ravel(),
            velocities.ravel(),
            self._torque,
        )
        if self.gait_periods:
            phases = 2.0 * math.pi * self._steps / np.asarray(self.gait_periods, np.float64)
            parts = (*parts, np.column_stack([np.sin(phases), np.cos(phases)]).ravel())
        return np.concatenate(parts).astype(np.float32)

    @property
    def reset_rng_state(self) -> dict[str, Any]:
        """The random state the latest reset drew its start pose from.

        Restoring it into ``np_random`` and resetting without a seed starts the
        same episode again: what a resumed training needs, since its
        checkpoint is written after the reset that began the current episode.
        """
        return copy.deepcopy(self._reset_rng_state)

    @property
    def episode_actions(self) -> np.ndarray:
        """The actions stepped since the latest reset, ``(steps, 8)``, as executed.

        A reset depends on nothing before it and the physics is deterministic, so
        resetting from :attr:`reset_rng_state` and stepping these again brings the
        env back to exactly its current state: how a training resumes mid-episode.
        """
        return np.array(self._episode_actions, dtype=np.float64).reshape(-1, 2 * N_FINGERS)

    @property
    def score_deg(self) -> float:
        """Yaw accumulated since reset, degrees (counter-clockwise positive)."""
        return math.degrees(self._yaw)

    @property
    def upright_score_deg(self) -> float:
        """Yaw accumulated over steps the object stayed upright (``reward.upright_yaw_step``)."""
        return math.degrees(self._upright_yaw)
