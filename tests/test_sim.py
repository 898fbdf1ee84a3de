"""The simulated hand on real PyBullet: API, determinism, physics sanity, bad input."""

from __future__ import annotations

import json
import math
import pathlib
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest
from gymnasium.utils.env_checker import check_env

import cpd.sim
from cpd.sim.env import TORQUE_RATE, TORQUE_SCALE
from cpd.sim.finger import FingerDefinition
from cpd.sim.objects import VARIANTS
from cpd.sim.scene import Scene
from cpd.sim.scripted import GRIP_AND_TURN


def make(obj: str = "cube", **kwargs) -> gym.Env:
    return gym.make(cpd.sim.ENV_ID, object=obj, **kwargs)


def rollout(env: gym.Env, actions: np.ndarray, seed: int = 0) -> tuple[np.ndarray, float]:
    obs, _ = env.reset(seed=seed)
    observations = [obs]
    info = {"score": 0.0}
    for action in actions:
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        if terminated or truncated:
            break
    return np.stack(observations), info["score"]


def random_actions(n: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1, 1, (n, 8)).astype(np.float32)


@pytest.mark.parametrize("name", cpd.sim.OBJECT_NAMES)
def test_check_env_passes(name: str) -> None:
    env = make(name)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_observation_shape_and_layout() -> None:
    env = make("rect")
    obs, info = env.reset(seed=0)
    layout = env.unwrapped.observation_layout
    assert obs.shape == (262,) and obs.dtype == np.float32
    assert info["score"] == 0.0
    assert list(layout) == [
        "object_id",
        "object_position",
        "object_rpy",
        "object_velocity",
        "finger_link_positions",
        "finger_link_velocities",
        "applied_torques",
    ]
    assert sum(s.stop - s.start for s in layout.values()) == obs.size
    one_hot = obs[layout["object_id"]]
    assert one_hot.tolist() == [0, 0, 0, 1, 0]  # bunny, cross, cube, rect, teddy
    z = obs[layout["object_position"]][2]
    assert 1.75 < z < 2.8
    assert isinstance(env.unwrapped.client_id, int)
    env.close()


def test_one_hot_order_is_alphabetical_and_fixed() -> None:
    assert cpd.sim.OBJECT_NAMES == ("bunny", "cross", "cube", "rect", "teddy")
    assert list(cpd.sim.OBJECT_NAMES) == sorted(cpd.sim.CATALOG)


def test_unknown_object_lists_valid_names() -> None:
    with pytest.raises(ValueError, match=r"unknown object 'sphere'.*bunny, cross, cube"):
        make("sphere")


def test_unknown_reward_is_rejected() -> None:
    with pytest.raises(ValueError, match="unknown reward"):
        make("cube", reward="dense")


@pytest.mark.parametrize(
    "action, message",
    [
        (np.zeros(7, dtype=np.float32), "shape"),
        (np.full(8, np.nan, dtype=np.float32), "NaN"),
        (np.full(8, 1.5, dtype=np.float32), "outside"),
    ],
)
def test_bad_actions_are_rejected(action: np.ndarray, message: str) -> None:
    env = make("cube")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(action)
    env.close()


def test_same_seed_and_actions_give_identical_observations() -> None:
    actions = random_actions(30)
    env_a, env_b = make("cross", init_noise=0.1), make("cross", init_noise=0.1)
    obs_a, _ = rollout(env_a, actions, seed=7)
    obs_b, _ = rollout(env_b, actions, seed=7)
    obs_c, _ = rollout(env_a, actions, seed=8)
    np.testing.assert_array_equal(obs_a, obs_b)
    assert not np.array_equal(obs_a, obs_c)  # the seed moves the start pose
    env_a.close()
    env_b.close()


def test_interleaved_envs_match_a_separate_process() -> None:
    """Two envs stepped alternately in one process equal a run in another process."""
    actions = random_actions(20)
    env_a, env_b = make("cube"), make("teddy")
    env_a.reset(seed=3)
    env_b.reset(seed=3)
    for action in actions:
        obs_a, *_ = env_a.step(action)
        obs_b, *_ = env_b.step(-action)
    code = (
        "import sys, json, numpy as np, gymnasium as gym, cpd.sim\n"
        "acts = np.random.default_rng(1).uniform(-1, 1, (20, 8)).astype(np.float32)\n"
        "out = {}\n"
        "for name, sign in (('cube', 1), ('teddy', -1)):\n"
        "    env = gym.make(cpd.sim.ENV_ID, object=name); env.reset(seed=3)\n"
        "    for a in acts: obs, *_ = env.step(sign * a)\n"
        "    out[name] = obs.tolist()\n"
        "sys.stdout.write(json.dumps(out))\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    other = json.loads(result.stdout.strip().splitlines()[-1])
    np.testing.assert_array_equal(obs_a, np.array(other["cube"], dtype=np.float32))
    np.testing.assert_array_equal(obs_b, np.array(other["teddy"], dtype=np.float32))


def test_replaying_an_episode_from_its_reset_state_gives_its_state_back() -> None:
    """What a resumed training does mid-episode: reset from the saved state, step the actions."""
    env = make("rect", init_noise=0.05, gait_periods=[20])
    env.reset(seed=5)
    for action in random_actions(37):
        observation, *_ = env.step(action)
    actions, state = env.unwrapped.episode_actions, env.unwrapped.reset_rng_state
    assert actions.shape == (37, 8)
    again = make("rect", init_noise=0.05, gait_periods=[20])
    again.reset(seed=99)  # another episode first: the replay must not depend on it
    generator = np.random.Generator(np.random.PCG64())
    generator.bit_generator.state = state
    again.unwrapped.np_random = generator
    again.reset()
    for action in actions:
        replayed, *_ = again.step(action)
    np.testing.assert_array_equal(replayed, observation)
    assert again.unwrapped.score_deg == env.unwrapped.score_deg
    env.close()
    again.close()


@pytest.mark.parametrize("reset_mode", ["settle", "snapshot"])
@pytest.mark.parametrize("name", cpd.sim.OBJECT_NAMES)
def test_rollout_does_not_depend_on_earlier_episodes(name: str, reset_mode: str) -> None:
    """A fresh env equals one that ran random episodes with other seeds, at every step."""
    held = np.repeat(np.array([[-0.5, 0.3] * 4], dtype=np.float32), 100, axis=0)
    fresh_env = make(name, init_noise=0.02, reset_mode=reset_mode)
    fresh, fresh_score = rollout(fresh_env, held, seed=4)
    fresh_env.close()
    used = make(name, init_noise=0.02, reset_mode=reset_mode)
    for seed in (11, 12, 13):
        rollout(used, random_actions(60, seed=seed), seed=seed)
    again, again_score = rollout(used, held, seed=4)
    used.close()
    np.testing.assert_array_equal(fresh, again)
    assert fresh_score == again_score


@pytest.mark.parametrize("name", ["bunny", "cross"])
def test_visual_shapes_change_nothing_but_the_visual_shapes(name: str) -> None:
    """Scenes skip the renderer unless asked (most of a reset): the same bits either way."""
    actions = random_actions(30)
    plain, shown = (
        make(name, reset_mode="snapshot"),
        make(name, visual_shapes=True, reset_mode="snapshot"),
    )
    for seed in (0, 1):
        np.testing.assert_array_equal(
            rollout(plain, actions, seed)[0], rollout(shown, actions, seed)[0]
        )
    for env, expected in ((plain, False), (shown, True)):
        scene = env.unwrapped.scene
        shapes = p.getVisualShapeData(scene.object_id, physicsClientId=scene.client)
        assert bool(shapes) is expected
        env.close()


def test_closing_removes_the_scene_files() -> None:
    env = make("teddy", reset_mode="snapshot")
    env.reset(seed=0)
    directory = pathlib.Path(env.unwrapped.scene._files.directory)
    assert any(directory.iterdir())  # URDFs and the settled snapshot
    env.close()
    assert not directory.exists()


@pytest.mark.parametrize("name", [*cpd.sim.OBJECT_NAMES, *VARIANTS])
def test_zero_action_keeps_object_between_palm_and_plane(name: str) -> None:
    env = make(name)
    env.reset(seed=0)
    zero = np.zeros(8, dtype=np.float32)
    for _ in range(100):
        obs, _, terminated, truncated, _ = env.step(zero)
        assert not terminated
    assert truncated  # TimeLimit at 100 steps
    x, y, z = obs[env.unwrapped.observation_layout["object_position"]]
    assert 1.2 < z < 2.8 and math.hypot(x, y) < 0.6, (name, x, y, z)
    env.close()


def _penetration(scene: Scene, body: int) -> float:
    points = p.getClosestPoints(scene.object_id, body, 0.05, physicsClientId=scene.client)
    return min((pt[8] for pt in points), default=1.0)


@pytest.mark.parametrize("name", ["cross", "cube", "rect", *VARIANTS])
def test_settled_object_is_clear_of_palm_and_plane(name: str) -> None:
    """Beyond solver slop; the authors' bunny is the one that is not (next test)."""
    env = make(name)
    env.reset(seed=0)
    scene = env.unwrapped.scene
    for body in (scene.palm_id, scene.plane_id):
        assert _penetration(scene, body) > -0.01, name
    env.close()


def test_authors_bunny_settles_inside_the_palm_and_variants_share_its_one_hot() -> None:
    authors, clean = make("bunny"), make("bunny-clean")
    obs_authors, _ = authors.reset(seed=0)
    obs_clean, _ = clean.reset(seed=0)
    assert _penetration(authors.unwrapped.scene, authors.unwrapped.scene.palm_id) < -0.05
    one_hot = authors.unwrapped.observation_layout["object_id"]
    np.testing.assert_array_equal(obs_authors[one_hot], obs_clean[one_hot])
    assert not np.array_equal(obs_authors, obs_clean)
    authors.close()
    clean.close()


def test_held_flexion_torque_settles_near_tau_over_k() -> None:
    """Free space (no object, palm or gravity): driven joints settle at ~tau/k."""
    finger = FingerDefinition()
    scene = Scene(None, 0.0004, finger)
    p.removeBody(scene.palm_id, physicsClientId=scene.client)  # bent fingers would touch it
    p.setGravity(0, 0, 0, physicsClientId=scene.client)  # gravity would add its own moment
    tau = -0.1 * TORQUE_SCALE  # negative flexion bends toward the palm; small: no finger contact
    torques = np.zeros((25, 8))
    torques[:, 0::2] = tau
    tips_before = scene.finger_links()[0][:, -1, :2]
    for _ in range(200):  # 2 s
        scene.advance(torques)
    angles = scene.joint_angles()
    expected = tau / finger.axes[0].stiffness
    np.testing.assert_allclose(angles[:, 0::2], expected, rtol=0.1)
    np.testing.assert_allclose(angles[:, 1::2], 0.0, atol=1e-3)
    tips_after = scene.finger_links()[0][:, -1, :2]
    assert np.all(np.linalg.norm(tips_after, axis=1) < np.linalg.norm(tips_before, axis=1) - 0.2)
    scene.close()


def test_torque_ramps_at_the_specified_rate() -> None:
    env = make("cube")
    obs, _ = env.reset(seed=0)
    torque_slice = env.unwrapped.observation_layout["applied_torques"]
    action = np.array([1, -1, 0.5, 0, 0, 0, 0, 0], dtype=np.float32)
    per_step = TORQUE_RATE * 0.01
    for step in range(1, 31):
        obs, *_ = env.step(action)
        expected = np.sign(action) * np.minimum(per_step * step, np.abs(action) * TORQUE_SCALE)
        np.testing.assert_allclose(obs[torque_slice], expected, rtol=1e-5, atol=1e-5)
    env.close()


def test_constant_grip_and_turn_rotates_the_cube() -> None:
    env = make("cube")
    _, score = rollout(env, np.repeat(GRIP_AND_TURN[None], 100, axis=0))
    assert score > 30.0
    _, mirrored = rollout(env, np.repeat((GRIP_AND_TURN * np.tile([1, -1], 4))[None], 100, axis=0))
    assert mirrored < -30.0  # the opposite adduction turns it clockwise
    env.close()


def test_upright_score_follows_the_score_until_the_object_tips_over() -> None:
    env = make("cube", reset_mode="snapshot")
    env.reset(seed=0)
    info = {}
    for _ in range(40):
        _, _, _, _, info = env.step(GRIP_AND_TURN)
    assert info["score"] > 10.0
    assert info["upright_score"] == pytest.approx(info["score"])  # a cube held upright
    scene = env.unwrapped.scene
    pose = scene.object_pose()
    scene.set_object_pose(pose.position, [math.pi / 2, 0.0, float(pose.rpy[2])])
    before = info["upright_score"]
    for _ in range(10):
        _, _, _, _, info = env.step(GRIP_AND_TURN)
    assert info["upright_score"] == pytest.approx(before)  # no yaw counts once tipped
    env.close()


def test_package_directory_stays_untouched(tmp_path) -> None:
    package = pathlib.Path(cpd.sim.__file__).parent
    before = sorted(path.name for path in package.iterdir())
    make("bunny").reset(seed=0)
    assert sorted(path.name for path in package.iterdir()) == before


def test_gait_clock_appends_sin_cos_per_period_after_the_layout() -> None:
    plain, clocked = make("cube"), make("cube", gait_periods=(20, 50))
    assert plain.unwrapped.gait_periods == ()
    assert "gait_clock" not in plain.unwrapped.observation_layout
    obs, _ = plain.reset(seed=3)
    obs_clock, _ = clocked.reset(seed=3)
    assert obs.shape == (262,) and obs_clock.shape == (266,)
    assert clocked.observation_space.shape == (266,)
    assert clocked.unwrapped.observation_layout["gait_clock"] == slice(262, 266)
    np.testing.assert_array_equal(obs_clock[:262], obs)
    np.testing.assert_array_equal(obs_clock[262:], np.float32([0, 1, 0, 1]))
    action = random_actions(1)[0]
    obs, *_ = plain.step(action)
    obs_clock, *_ = clocked.step(action)
    np.testing.assert_array_equal(obs_clock[:262], obs)
    phases = 2 * np.pi * np.array([1 / 20, 1 / 50])
    expected = np.float32(
        [np.sin(phases[0]), np.cos(phases[0]), np.sin(phases[1]), np.cos(phases[1])]
    )
    np.testing.assert_array_equal(obs_clock[262:], expected)
    with pytest.raises(ValueError, match="gait_periods"):
        make("cube", gait_periods=(0,))
    plain.close()
    clocked.close()
