"""Rerun recordings: real PyBullet episodes written to real files, read back with rerun."""

from __future__ import annotations

import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pybullet as p
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from cpd.recordings.record import (
    ACTION_ENTITY,
    APPLICATION_ID,
    REWARD_ENTITY,
    STEP_TIMELINE,
    YAW_ENTITY,
    _link_frame,
    _visual_shapes,
    record_rollout,
)
from cpd.sim import ENV_ID, InHandRotationEnv, get_object
from cpd.sim.finger import FingerDefinition
from cpd.store.provenance import sha256_file

RERUN_CLI = Path(sys.executable).with_name("rerun")


@pytest.fixture(autouse=True)
def strict_rerun() -> Iterator[None]:
    """Make rerun raise on misuse (wrong component types, bad paths) instead of warning."""
    rr.set_strict_mode(True)
    yield
    rr.set_strict_mode(False)


def _verify(path: Path) -> None:
    result = subprocess.run(
        [str(RERUN_CLI), "rrd", "verify", str(path)],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stdout + result.stderr


def _entities(path: Path) -> dict[str, list[Any]]:
    """Chunks of the recording (not the blueprint), by entity path."""
    by_entity: dict[str, list[Any]] = {}
    for chunk in RrdReader(path).stream():
        by_entity.setdefault(chunk.entity_path, []).append(chunk)
    return by_entity


def _static(chunks: list[Any], component: str) -> Any:
    """The one static value of ``component``."""
    [value] = [
        row
        for chunk in chunks
        if chunk.is_static and component in chunk.to_record_batch().schema.names
        for row in chunk.to_record_batch().column(component).to_pylist()
    ]
    return value


def _series(chunks: list[Any], component: str) -> dict[int, Any]:
    """Step -> value of ``component`` over the step timeline."""
    series = {}
    for chunk in chunks:
        if chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        steps = batch.column(STEP_TIMELINE).to_pylist()
        series.update(zip(steps, batch.column(component).to_pylist(), strict=True))
    return series


def _only_file_is(directory: Path, name: str) -> None:
    assert [f.name for f in directory.iterdir()] == [name]


def test_zero_action_cube_recording(tmp_path: Path) -> None:
    out = tmp_path / "cube.rrd"
    summary = record_rollout(None, "cube", out)

    assert summary.steps == 100
    _only_file_is(tmp_path, "cube.rrd")
    _verify(out)
    reader = RrdReader(out)
    [recording] = reader.recordings()
    assert recording.application_id == APPLICATION_ID
    assert reader.blueprints(), "the default blueprint travels with the recording"

    entities = _entities(out)
    for finger in range(4):
        assert f"/world/finger_{finger}/base/boxes" in entities
        for link in range(10):
            assert f"/world/finger_{finger}/link_{link:02d}/boxes" in entities
        assert f"/world/finger_{finger}/link_09/spheres" in entities  # the fingertip
    assert "/world/palm/base/cylinders" in entities
    assert "/world/object/base/boxes" in entities
    assert _static(entities["/world/object/base/boxes"], "Boxes3D:half_sizes") == [[0.5] * 3]

    # The box of link 0 (segment 1) sits at (0, 0, h/2) minus the neutral-axis offset
    # in its URDF frame; the base carries the merged segment 0 above the base box.
    finger = FingerDefinition()
    height = finger.link_size[2]
    offset = np.array(finger.axes[0].neutral_axis_offset)
    centres = _static(entities["/world/finger_0/link_00/boxes"], "Boxes3D:centers")
    np.testing.assert_allclose(centres, [np.array([0, 0, height / 2]) - offset], atol=1e-9)
    base_centres = _static(entities["/world/finger_0/base/boxes"], "Boxes3D:centers")
    np.testing.assert_allclose(base_centres, [[0, 0, 0.1], [0, 0, 0.25]], atol=1e-9)

    poses = _series(entities["/world/object/base"], "Transform3D:translation")
    assert sorted(poses) == list(range(101))
    yaw = _series(entities[f"/{YAW_ENTITY}"], "Scalars:scalars")
    assert yaw[0] == [0.0]
    assert yaw[100] == [summary.score_deg]
    actions = _series(entities[f"/{ACTION_ENTITY}"], "Scalars:scalars")
    assert sorted(actions) == list(range(1, 101))
    assert all(a == [0.0] * 8 for a in actions.values())
    rewards = _series(entities[f"/{REWARD_ENTITY}"], "Scalars:scalars")
    assert sum(r[0] for r in rewards.values()) == pytest.approx(summary.total_reward)


def test_ppo_policy_on_teddy_recording(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    # The fast 0.001 s substep: this test is about the mesh and the policy, not the physics.
    physics = {"bullet_time_step": 0.001}
    env = gym.make(ENV_ID, object="teddy", **physics)
    model_path = tmp_path / "policy.zip"
    PPO("MlpPolicy", env, n_steps=64, batch_size=64, seed=0, device="cpu").save(model_path)
    env.close()
    out = tmp_path / "teddy.rrd"

    summary = record_rollout(model_path, "teddy", out, **physics)

    _verify(out)
    entities = _entities(out)
    mesh = entities["/world/object/base/mesh_0"]
    assert _static(mesh, "Asset3D:media_type") == ["model/obj"]
    spec = get_object("teddy")
    [part] = spec.parts
    [blob] = _static(mesh, "Asset3D:blob")
    assert bytes(blob) == Path(spec.mesh_path(part)).read_bytes()
    np.testing.assert_allclose(_static(mesh, "Transform3D:scale"), [part.size])
    np.testing.assert_allclose(_static(mesh, "Transform3D:translation"), [part.xyz], atol=1e-6)
    properties = entities["/__properties/cpd"]
    assert _static(properties, "model_sha256") == [sha256_file(model_path)]
    assert _static(properties, "object") == ["teddy"]
    yaw = _series(entities[f"/{YAW_ENTITY}"], "Scalars:scalars")
    assert yaw[max(yaw)] == [summary.score_deg]
    assert max(yaw) == summary.steps
    actions = np.array(list(_series(entities[f"/{ACTION_ENTITY}"], "Scalars:scalars").values()))
    assert actions.shape == (summary.steps, 8)
    assert np.all(np.abs(actions) <= 1.0)
    assert np.any(actions != 0.0)

    # Same inputs, same episode and the same recording id.
    again = tmp_path / "again.rrd"
    assert record_rollout(model_path, "teddy", again, **physics) == summary
    [first], [second] = RrdReader(out).recordings(), RrdReader(again).recordings()
    assert first.recording_id == second.recording_id


def test_unknown_object_writes_nothing(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="unknown object 'sphere'"):
        record_rollout(None, "sphere", tmp_path / "sphere.rrd")
    assert list(tmp_path.iterdir()) == []


def test_disabled_rerun_is_an_error_not_an_empty_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RERUN", "off")
    with pytest.raises(RuntimeError, match="RERUN=off"):
        record_rollout(None, "cube", tmp_path / "cube.rrd")
    assert list(tmp_path.iterdir()) == []


def test_policy_for_another_task_is_rejected_before_writing(tmp_path: Path) -> None:
    from stable_baselines3 import PPO

    model_path = tmp_path / "pendulum.zip"
    PPO("MlpPolicy", "Pendulum-v1", n_steps=64, batch_size=64, device="cpu").save(model_path)
    with pytest.raises(ValueError, match=r"pendulum\.zip"):
        record_rollout(model_path, "cube", tmp_path / "cube.rrd")
    _only_file_is(tmp_path, "pendulum.zip")


def test_failure_mid_episode_keeps_the_previous_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "cube.rrd"
    out.write_bytes(b"previous recording")

    def broken_step(self: InHandRotationEnv, action: np.ndarray) -> None:
        raise RuntimeError("simulated crash")

    monkeypatch.setattr(InHandRotationEnv, "step", broken_step)
    with pytest.raises(RuntimeError, match="simulated crash"):
        record_rollout(None, "cube", out)
    assert out.read_bytes() == b"previous recording"
    _only_file_is(tmp_path, "cube.rrd")


def test_link_frames_put_visuals_where_the_collision_shapes_are() -> None:
    """Visual frames (URDF link frame) and collision frames (centre of mass) must agree."""
    env = gym.make(ENV_ID, object="cube", visual_shapes=True)
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.full(8, 0.8, dtype=np.float32))
    scene = env.unwrapped.scene
    c = scene.client
    body = scene.finger_ids[1]
    for link in [-1, *scene.joint_indices]:
        visual = next(s for s in _visual_shapes(c, body)[link] if s.geometry == p.GEOM_BOX)
        frame = _link_frame(c, body, link)
        visual_centre, _ = p.multiplyTransforms(*frame, visual.position, visual.orientation)

        collision = p.getCollisionShapeData(body, link, physicsClientId=c)[0]
        assert collision[2] == p.GEOM_BOX
        if link == -1:
            com = p.getBasePositionAndOrientation(body, physicsClientId=c)
        else:
            com = p.getLinkState(body, link, computeForwardKinematics=1, physicsClientId=c)[:2]
        collision_centre, _ = p.multiplyTransforms(*com, collision[5], collision[6])
        np.testing.assert_allclose(visual_centre, collision_centre, atol=1e-6)
    env.close()
