"""Tests for the demonstration format: sampling, HDF5 roundtrip, validation, atomicity."""

from __future__ import annotations

import logging
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
import pytest
import torch
from stable_baselines3 import PPO

from cpd.demos import format as demos_format
from cpd.demos.format import (
    FORMAT_VERSION,
    DemoFormatError,
    Demonstrations,
    load_demos,
    read_provenance,
    write_demos,
)
from cpd.demos.sample import sample_demos

PROVENANCE = {"config_hash": "abc123", "seed": 7, "lr": 0.001, "torch": "2.13.0"}


class TinyEnv(gym.Env):
    """Three-dim linear system with the hand's action space and an ``info["score"]``.

    Early termination when ``|x0|`` leaves 0.25, time limit at ``horizon`` steps;
    it asserts that actions arrive clipped to the action space.
    """

    observation_space = gym.spaces.Box(-np.inf, np.inf, shape=(3,), dtype=np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, shape=(8,), dtype=np.float32)

    def __init__(self, horizon: int = 12) -> None:
        self.horizon = horizon

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._state = self.np_random.uniform(-0.1, 0.1, size=3).astype(np.float32)
        self._t = 0
        self._yaw_rad = 0.0
        return self._state.copy(), {}

    def step(self, action: np.ndarray):
        assert self.action_space.contains(action)
        self._t += 1
        self._state = (0.9 * self._state + 0.1 * action[:3]).astype(np.float32)
        self._yaw_rad += 0.1 * float(action[3])
        terminated = bool(abs(self._state[0]) > 0.25)
        truncated = self._t >= self.horizon
        info = {"score": float(np.degrees(self._yaw_rad))}
        return self._state.copy(), float(action[0]), terminated, truncated, info


def make_demos(lengths: tuple[int, ...] = (3, 5, 5), obs_dim: int = 4) -> Demonstrations:
    rng = np.random.default_rng(0)
    n = sum(lengths)
    episode = np.repeat(np.arange(len(lengths), dtype=np.int64), lengths)
    rewards = rng.normal(size=n).astype(np.float32)
    return Demonstrations(
        object_name="cube",
        obs=rng.normal(size=(n, obs_dim)).astype(np.float32),
        actions=rng.normal(size=(n, 8)).astype(np.float32),
        action_mean=rng.normal(size=(n, 8)).astype(np.float32),
        action_log_std=rng.normal(size=(n, 8)).astype(np.float32),
        rewards=rewards,
        episode=episode,
        episode_return=np.bincount(episode, weights=rewards).astype(np.float64),
        episode_score=rng.normal(100.0, 10.0, size=len(lengths)),
    )


def assert_demos_equal(a: Demonstrations, b: Demonstrations) -> None:
    assert a.object_name == b.object_name
    for name in (
        "obs",
        "actions",
        "action_mean",
        "action_log_std",
        "rewards",
        "episode",
        "episode_return",
        "episode_score",
    ):
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype, name
        assert x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), name


@pytest.fixture(scope="module")
def policy():
    torch.manual_seed(0)
    model = PPO("MlpPolicy", TinyEnv(), seed=0, device="cpu", n_steps=64, batch_size=32)
    return model.policy


def test_roundtrip_and_provenance(tmp_path: Path) -> None:
    demos = make_demos()
    path = tmp_path / "cube.hdf5"
    write_demos(path, demos, PROVENANCE)
    assert_demos_equal(load_demos(path), demos)
    assert read_provenance(path) == {
        **PROVENANCE,
        "format_version": FORMAT_VERSION,
        "object": "cube",
    }


def test_layout(tmp_path: Path) -> None:
    demos = make_demos(lengths=(3, 5, 5))
    path = tmp_path / "cube.hdf5"
    write_demos(path, demos, PROVENANCE, max_episode_steps=5)
    with h5py.File(path, "r") as f:
        assert sorted(f["data"]) == ["demo_0", "demo_1", "demo_2"]
        demo = f["data/demo_1"]
        assert set(demo) == {
            "obs",
            "actions",
            "rewards",
            "terminated",
            "truncated",
            "action_mean",
            "action_log_std",
        }
        assert demo["obs"].shape == (5, 4)
        assert demo["obs"].dtype == np.float32
        assert demo["obs"].compression == "gzip"
        assert demo["obs"].chunks is not None
        assert demo.attrs["seed"] == PROVENANCE["seed"] + 1
        assert demo.attrs["length"] == 5
        assert demo.attrs["return"] == pytest.approx(demos.episode_return[1])
        assert demo.attrs["score"] == pytest.approx(demos.episode_score[1])
        np.testing.assert_array_equal(f["episodes/length"][()], [3, 5, 5])
        np.testing.assert_array_equal(f["episodes/seed"][()], [7, 8, 9])
        np.testing.assert_array_equal(f["episodes/score"][()], demos.episode_score)
        np.testing.assert_array_equal(f["episodes/return"][()], demos.episode_return)
        # Episode 0 ended before the 5-step limit (terminated), the others at it.
        np.testing.assert_array_equal(f["data/demo_0/terminated"][()], [0, 0, 1])
        np.testing.assert_array_equal(f["data/demo_0/truncated"][()], [0, 0, 0])
        np.testing.assert_array_equal(f["data/demo_2/terminated"][()], [0] * 5)
        np.testing.assert_array_equal(f["data/demo_2/truncated"][()], [0, 0, 0, 0, 1])
        assert f.attrs["format_version"] == FORMAT_VERSION
        assert f.attrs["object"] == "cube"


def test_step_flags_default_horizon_is_longest_episode() -> None:
    terminated, truncated = make_demos(lengths=(2, 3)).step_flags()
    np.testing.assert_array_equal(terminated, [0, 1, 0, 0, 0])
    np.testing.assert_array_equal(truncated, [0, 0, 0, 0, 1])


def test_write_is_byte_identical_on_repeat(tmp_path: Path) -> None:
    demos = make_demos()
    write_demos(tmp_path / "a.hdf5", demos, PROVENANCE)
    write_demos(tmp_path / "b.hdf5", demos, PROVENANCE)
    assert (tmp_path / "a.hdf5").read_bytes() == (tmp_path / "b.hdf5").read_bytes()


def test_truncated_file(tmp_path: Path) -> None:
    path = tmp_path / "cube.hdf5"
    write_demos(path, make_demos(), PROVENANCE)
    content = path.read_bytes()
    path.write_bytes(content[: len(content) // 2])
    with pytest.raises(DemoFormatError, match=r"cube\.hdf5"):
        load_demos(path)


def test_foreign_hdf5_file(tmp_path: Path) -> None:
    path = tmp_path / "foreign.hdf5"
    with h5py.File(path, "w") as f:
        f.create_dataset("data", data=np.arange(3))
    with pytest.raises(DemoFormatError, match=r"foreign\.hdf5.*format_version"):
        load_demos(path)
    with pytest.raises(DemoFormatError, match="format_version"):
        read_provenance(path)


def test_non_hdf5_file(tmp_path: Path) -> None:
    path = tmp_path / "notes.hdf5"
    path.write_text("not an HDF5 file\n")
    with pytest.raises(DemoFormatError, match=r"notes\.hdf5.*not a readable HDF5"):
        load_demos(path)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match=r"absent\.hdf5"):
        load_demos(tmp_path / "absent.hdf5")


def test_wrong_format_version(tmp_path: Path) -> None:
    path = tmp_path / "cube.hdf5"
    write_demos(path, make_demos(), PROVENANCE)
    with h5py.File(path, "a") as f:
        f.attrs["format_version"] = FORMAT_VERSION + 1
    with pytest.raises(DemoFormatError, match=f"format_version {FORMAT_VERSION + 1}"):
        load_demos(path)


@pytest.mark.parametrize(
    ("removed", "message"),
    [("episodes", "missing group '/episodes'"), ("data/demo_1/actions", "demo_1/actions")],
)
def test_missing_group_or_dataset(tmp_path: Path, removed: str, message: str) -> None:
    path = tmp_path / "cube.hdf5"
    write_demos(path, make_demos(), PROVENANCE)
    with h5py.File(path, "a") as f:
        del f[removed]
    with pytest.raises(DemoFormatError, match=message):
        load_demos(path)


def test_failed_write_leaves_no_partial_or_temp_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls = []

    def failing_create_dataset(*args: object) -> None:
        calls.append(args)
        if len(calls) == 4:
            raise RuntimeError("disk full")

    monkeypatch.setattr(demos_format, "_create_dataset", failing_create_dataset)
    path = tmp_path / "cube.hdf5"
    with pytest.raises(RuntimeError, match="disk full"):
        write_demos(path, make_demos(), PROVENANCE)
    assert list(tmp_path.iterdir()) == []

    path.write_bytes(b"previous")
    calls.clear()
    with pytest.raises(RuntimeError, match="disk full"):
        write_demos(path, make_demos(), PROVENANCE)
    assert list(tmp_path.iterdir()) == [path]
    assert path.read_bytes() == b"previous"


def test_provenance_needs_seed_and_plain_values(tmp_path: Path) -> None:
    path = tmp_path / "cube.hdf5"
    with pytest.raises(ValueError, match="'seed'"):
        write_demos(path, make_demos(), {"config_hash": "abc"})
    with pytest.raises(ValueError, match="reserved"):
        write_demos(path, make_demos(), {**PROVENANCE, "object": "rect"})
    with pytest.raises(ValueError, match="str, int or float"):
        write_demos(path, make_demos(), {**PROVENANCE, "flag": True})
    assert list(tmp_path.iterdir()) == []


def test_sampling_is_deterministic(policy, caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.INFO, logger="cpd.demos.sample"):
        first = sample_demos(policy, TinyEnv, n_episodes=6, seed=3, object_name="cube")
    second = sample_demos(policy, TinyEnv, n_episodes=6, seed=3, object_name="cube")
    other = sample_demos(policy, TinyEnv, n_episodes=6, seed=4, object_name="cube")
    assert_demos_equal(first, second)
    assert first.actions.tobytes() != other.actions.tobytes()
    assert "6/6 episodes" in caplog.text
    assert "episodes/s" in caplog.text


def test_sampling_content(policy, tmp_path: Path) -> None:
    demos = sample_demos(policy, TinyEnv, n_episodes=4, seed=10, object_name="cube")
    assert demos.n_episodes == 4
    assert demos.obs.shape == (demos.n_transitions, 3)
    assert demos.actions.shape == (demos.n_transitions, 8)
    assert demos.obs.dtype == demos.actions.dtype == np.float32
    assert np.all(demos.episode_length <= 12)
    # Episode i starts from reset(seed=seed + i).
    starts = np.flatnonzero(np.r_[True, np.diff(demos.episode) != 0])
    for i, start in enumerate(starts):
        expected_obs, _ = TinyEnv().reset(seed=10 + i)
        np.testing.assert_array_equal(demos.obs[start], expected_obs)
    # Mean and log-std are the policy's Gaussian; actions are unclipped samples of it.
    with torch.no_grad():
        dist = policy.get_distribution(torch.as_tensor(demos.obs)).distribution
    np.testing.assert_allclose(demos.action_mean, dist.loc.numpy(), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(demos.action_log_std, np.log(dist.scale.numpy()), atol=1e-6)
    assert np.abs(demos.actions).max() > 1.0
    assert not np.allclose(demos.actions, demos.action_mean)
    np.testing.assert_allclose(
        demos.episode_return, np.bincount(demos.episode, weights=demos.rewards), rtol=1e-5
    )
    path = tmp_path / "cube.hdf5"
    write_demos(path, demos, {**PROVENANCE, "seed": 10}, max_episode_steps=12)
    assert_demos_equal(load_demos(path), demos)


class NoScoreEnv(TinyEnv):
    def step(self, action: np.ndarray):
        obs, reward, terminated, truncated, _ = super().step(action)
        return obs, reward, terminated, truncated, {}


def test_sampling_needs_score(policy) -> None:
    with pytest.raises(KeyError, match="score"):
        sample_demos(policy, NoScoreEnv, n_episodes=1, seed=0, object_name="cube")
