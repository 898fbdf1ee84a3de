"""Rerun recordings of one episode: the hand and object in 3D, yaw, reward and actions.

A recording is for looking at what a policy does, so the 3D scene is taken from
PyBullet's own visual shapes (what is simulated, merged helper links and all)
rather than re-derived from the definitions. Geometry is logged once as static
data under one entity per PyBullet link; each step only logs that link's world
pose. Timelines: ``step`` (0 = the state after reset, ``t`` = after the t-th
action) and ``sim_time`` (seconds of episode time), so one file answers both
"what happened at step 37" and "how fast".
"""

from __future__ import annotations

import json
import logging
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import gymnasium as gym
import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from cpd.sim import ENV_ID, get_object
from cpd.sim.bullet import pybullet as p
from cpd.sim.env import ACTION_TIME
from cpd.sim.scene import N_FINGERS, PLANE_ORIGIN_Z, PLANE_THICKNESS, Scene
from cpd.store.provenance import atomic_path, sha256_file

logger = logging.getLogger(__name__)

APPLICATION_ID = "cpd"
STEP_TIMELINE = "step"
TIME_TIMELINE = "sim_time"
WORLD = "world"
YAW_ENTITY = "plots/yaw_deg"
REWARD_ENTITY = "plots/reward"
ACTION_ENTITY = "plots/action"
#: Series names of the 8 action components: a[2i] drives finger i's flexion joints,
#: a[2i + 1] its adduction joints (docs/design.md, "Control").
ACTION_NAMES: tuple[str, ...] = tuple(
    f"finger_{finger}/{axis}" for finger in range(N_FINGERS) for axis in ("flexion", "adduction")
)
# Namespace of the name-based (uuid5) recording ids: same inputs, same recording id.
_RECORDING_NAMESPACE = uuid.uuid5(uuid.NAMESPACE_URL, "cpd:record")
# Half the side of the square drawn where the object meets the plane (the plane is 200 wide).
_PLANE_HALF_SIDE = 2.0

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RolloutSummary:
    """What the recorded episode achieved; ``score_deg`` is the task score (yaw, degrees)."""

    score_deg: float
    total_reward: float
    steps: int


@dataclass(frozen=True)
class _Shape:
    """One PyBullet visual shape, placed in its link's URDF frame (getVisualShapeData's frame).

    ``dimensions`` are a box's extents, a sphere's (radius, _, _), a cylinder's
    (length, radius, _) or a mesh's scale.
    """

    geometry: int  # p.GEOM_BOX, p.GEOM_SPHERE, p.GEOM_CYLINDER or p.GEOM_MESH
    dimensions: tuple[float, float, float]
    mesh_file: str
    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]  # quaternion x, y, z, w
    rgba: tuple[float, float, float, float]


@dataclass(frozen=True)
class _Link:
    """A rigid PyBullet link (``index`` -1 is the base) and the rerun entity that shows it."""

    entity: str
    body: int
    index: int
    shapes: tuple[_Shape, ...]


def _visual_shapes(client: int, body: int) -> dict[int, list[_Shape]]:
    """The visual shapes of ``body`` grouped by link index."""
    shapes: dict[int, list[_Shape]] = {}
    for data in p.getVisualShapeData(body, physicsClientId=client):
        _, link, geometry, dimensions, mesh_file, position, orientation, rgba = data[:8]
        shape = _Shape(geometry, dimensions, mesh_file.decode(), position, orientation, rgba)
        shapes.setdefault(link, []).append(shape)
    return shapes


def _scene_links(scene: Scene) -> list[_Link]:
    """Every link of the fingers, the palm and the object, with its entity path.

    Link entities are siblings (never nested), because each is posed in world
    coordinates and rerun composes a child's transform with its parent's.
    """
    links = []
    bodies = [(f"finger_{i}", body) for i, body in enumerate(scene.finger_ids)]
    bodies += [("palm", scene.palm_id), ("object", scene.object_id)]
    for name, body in bodies:
        for index, shapes in sorted(_visual_shapes(scene.client, body).items()):
            part = "base" if index == -1 else f"link_{index:02d}"
            links.append(_Link(f"{WORLD}/{name}/{part}", body, index, tuple(shapes)))
    return links


def _link_frame(client: int, body: int, index: int) -> tuple[Sequence[float], Sequence[float]]:
    """World position and xyzw quaternion of a link's URDF frame (where its visuals are placed).

    PyBullet reports a base's pose at its centre of mass, so the base's local
    inertial frame is undone; for links, getLinkState's entries 4/5 are the URDF frame.
    """
    if index == -1:
        position, orientation = p.getBasePositionAndOrientation(body, physicsClientId=client)
        inertial_position, inertial_orientation = p.getDynamicsInfo(
            body, -1, physicsClientId=client
        )[3:5]
        to_link = p.invertTransform(inertial_position, inertial_orientation)
        return p.multiplyTransforms(position, orientation, *to_link)
    state = p.getLinkState(body, index, computeForwardKinematics=1, physicsClientId=client)
    return state[4], state[5]


def _colors(shapes: Sequence[_Shape]) -> np.ndarray:
    return np.round(np.array([s.rgba for s in shapes]) * 255).astype(np.uint8)


def _log_geometry(rec: rr.RecordingStream, link: _Link) -> None:
    """Log ``link``'s shapes as static children of its entity, one batch per shape kind."""
    by_kind: dict[int, list[_Shape]] = {}
    for shape in link.shapes:
        by_kind.setdefault(shape.geometry, []).append(shape)
    solid = rr.components.FillMode.Solid
    for geometry, shapes in by_kind.items():
        centers = [s.position for s in shapes]
        quaternions = [rr.Quaternion(xyzw=s.orientation) for s in shapes]
        if geometry == p.GEOM_BOX:
            archetype = rr.Boxes3D(
                sizes=[s.dimensions for s in shapes],
                centers=centers,
                quaternions=quaternions,
                colors=_colors(shapes),
                fill_mode=solid,
            )
            rec.log(f"{link.entity}/boxes", archetype, static=True)
        elif geometry == p.GEOM_SPHERE:
            archetype = rr.Ellipsoids3D(
                radii=[s.dimensions[0] for s in shapes],
                centers=centers,
                colors=_colors(shapes),
                fill_mode=solid,
            )
            rec.log(f"{link.entity}/spheres", archetype, static=True)
        elif geometry == p.GEOM_CYLINDER:
            # PyBullet and rerun cylinders both run along the local z axis, centred.
            archetype = rr.Cylinders3D(
                lengths=[s.dimensions[0] for s in shapes],
                radii=[s.dimensions[1] for s in shapes],
                centers=centers,
                quaternions=quaternions,
                colors=_colors(shapes),
                fill_mode=solid,
            )
            rec.log(f"{link.entity}/cylinders", archetype, static=True)
        elif geometry == p.GEOM_MESH:
            # URDF places a mesh as translate * rotate * scale, the order Transform3D applies.
            for k, shape in enumerate(shapes):
                entity = f"{link.entity}/mesh_{k}"
                placement = rr.Transform3D(
                    translation=shape.position,
                    quaternion=rr.Quaternion(xyzw=shape.orientation),
                    scale=shape.dimensions,
                )
                albedo = _colors([shape])[0]
                rec.log(entity, placement, static=True)
                rec.log(entity, rr.Asset3D(path=shape.mesh_file, albedo_factor=albedo), static=True)
        else:
            raise ValueError(
                f"{link.entity}: no rerun shape for PyBullet geometry type {geometry}; "
                "expected box, sphere, cylinder or mesh"
            )


def _log_static(rec: rr.RecordingStream, links: Sequence[_Link]) -> None:
    """Axes, the plane's contact surface, every link's geometry and the series' names."""
    # Gravity is +z (the hand is inverted), so +z is "down" in the viewer.
    rec.log(WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
    plane_z = PLANE_ORIGIN_Z - PLANE_THICKNESS
    plane = rr.Boxes3D(
        half_sizes=[(_PLANE_HALF_SIDE, _PLANE_HALF_SIDE, 0.0)],
        centers=[(0.0, 0.0, plane_z)],
        colors=[(128, 128, 128)],
    )
    rec.log(f"{WORLD}/plane", plane, static=True)
    for link in links:
        _log_geometry(rec, link)
    rec.log(YAW_ENTITY, rr.SeriesLines(names="yaw (deg)"), static=True)
    rec.log(REWARD_ENTITY, rr.SeriesLines(names="reward"), static=True)
    rec.log(ACTION_ENTITY, rr.SeriesLines(names=list(ACTION_NAMES)), static=True)


def _log_poses(rec: rr.RecordingStream, client: int, links: Sequence[_Link]) -> None:
    for link in links:
        position, orientation = _link_frame(client, link.body, link.index)
        pose = rr.Transform3D(translation=position, quaternion=rr.Quaternion(xyzw=orientation))
        rec.log(link.entity, pose)


def _blueprint() -> rrb.Blueprint:
    """The 3D view beside yaw, reward and action plots, on the step timeline at real-time speed."""
    plots = rrb.Vertical(
        rrb.TimeSeriesView(origin=YAW_ENTITY, name="yaw (deg)"),
        rrb.TimeSeriesView(origin=REWARD_ENTITY, name="reward"),
        rrb.TimeSeriesView(origin=ACTION_ENTITY, name="actions"),
    )
    return rrb.Blueprint(
        rrb.Horizontal(rrb.Spatial3DView(origin=WORLD, name="hand"), plots, column_shares=[3, 2]),
        rrb.TimePanel(timeline=STEP_TIMELINE, fps=1.0 / ACTION_TIME),
    )


def _load_policy(
    model_path: Path | None, env: gym.Env, seed: int, deterministic: bool
) -> tuple[Policy, str | None]:
    """The policy as ``observation -> action``, and the model file's sha256 (None: zero actions)."""
    if model_path is None:
        zero = np.zeros(env.action_space.shape, dtype=np.float32)
        return (lambda _observation: zero), None
    # Imported here: stable-baselines3 (and torch) take seconds to import.
    from cpd.store.inputs import load_model

    model = load_model(model_path, producer="select_expert or distill")
    if model.observation_space.shape != env.observation_space.shape:
        raise ValueError(
            f"{model_path}: policy expects observations of shape {model.observation_space.shape}, "
            f"the environment gives {env.observation_space.shape}"
        )
    if model.action_space.shape != env.action_space.shape:
        raise ValueError(
            f"{model_path}: policy emits actions of shape {model.action_space.shape}, "
            f"the environment takes {env.action_space.shape}"
        )
    if not deterministic:
        # Stochastic actions come from torch's global generator.
        model.set_random_seed(seed)

    def act(observation: np.ndarray) -> np.ndarray:
        action, _ = model.predict(observation, deterministic=deterministic)
        return action

    return act, sha256_file(model_path)


def _recording_id(inputs: dict[str, object]) -> str:
    """A name-based UUID of everything that determines the episode."""
    return str(uuid.uuid5(_RECORDING_NAMESPACE, json.dumps(inputs, sort_keys=True)))


def _open_stream(inputs: dict[str, object]) -> rr.RecordingStream:
    """A recording stream whose id and contents depend on ``inputs``, not on the wall clock.

    The recording properties (a start time) and the ``log_time`` timeline are left
    out. Batching never flushes on its own: an episode is small, and one chunk
    per entity at the end halves the file compared with time-based flushing.
    """
    rec = rr.RecordingStream(
        APPLICATION_ID,
        recording_id=_recording_id(inputs),
        send_properties=False,
        batcher_config=rr.ChunkBatcherConfig.NEVER(),
    )
    if not rec.is_enabled():
        raise RuntimeError("rerun logging is disabled (environment variable RERUN=off)")
    rec.set_log_time_enabled(False)
    return rec


def record_rollout(
    model_path: str | Path | None,
    object_name: str,
    out_path: str | Path,
    *,
    bullet_time_step: float = 0.0004,
    init_noise: float = 0.0,
    reward: str = "paper",
    solver_iterations: int | None = None,
    reset_mode: str = "settle",
    gait_periods: Sequence[int] = (),
    seed: int = 0,
    deterministic: bool = True,
    name: str | None = None,
) -> RolloutSummary:
    """Run one episode of a PPO policy on ``object_name`` and write it as a rerun ``.rrd``.

    ``model_path`` is a stable-baselines3 PPO ``.zip``; ``None`` holds every action
    at zero. ``seed`` seeds the reset (and stochastic actions). ``name`` is the
    recording's name in the viewer (default: the model file's name and the
    object). The file appears at ``out_path`` only once complete; on failure
    nothing is left there.
    """
    get_object(object_name)  # an unknown name fails here, before any work
    model = Path(model_path) if model_path is not None else None
    policy_label = str(model) if model is not None else "zero action"
    env = gym.make(
        ENV_ID,
        object=object_name,
        bullet_time_step=bullet_time_step,
        init_noise=init_noise,
        reward=reward,
        solver_iterations=solver_iterations,
        reset_mode=reset_mode,
        gait_periods=tuple(gait_periods),
        visual_shapes=True,
    )
    try:
        policy, model_sha256 = _load_policy(model, env, seed, deterministic)
        inputs: dict[str, object] = {
            "object": object_name,
            "model_sha256": model_sha256,
            "bullet_time_step": bullet_time_step,
            "init_noise": init_noise,
            "reward": reward,
            "solver_iterations": solver_iterations,
            "reset_mode": reset_mode,
            "gait_periods": list(gait_periods),
            "seed": seed,
            "deterministic": deterministic,
        }
        rec = _open_stream(inputs)
        with atomic_path(out_path) as tmp:
            rec.save(tmp, default_blueprint=_blueprint())
            try:
                rec.send_recording_name(name or f"{Path(policy_label).name} on {object_name}")
                rec.send_property("cpd", rr.AnyValues(policy=policy_label, **inputs))
                summary = _record_episode(rec, env, policy, seed)
            finally:
                rec.flush()
                rec.disconnect()
    finally:
        env.close()
    logger.info(
        "recorded %s on %s: %d steps, score %.1f deg, return %.1f -> %s",
        policy_label,
        object_name,
        summary.steps,
        summary.score_deg,
        summary.total_reward,
        out_path,
    )
    return summary


def _record_episode(
    rec: rr.RecordingStream, env: gym.Env, policy: Policy, seed: int
) -> RolloutSummary:
    """Reset, then step ``policy`` to the episode's end, logging every state."""
    observation, info = env.reset(seed=seed)
    scene: Scene = env.unwrapped.scene
    links = _scene_links(scene)
    _log_static(rec, links)
    step, total_reward = 0, 0.0
    rec.set_time(STEP_TIMELINE, sequence=step)
    rec.set_time(TIME_TIMELINE, duration=0.0)
    _log_poses(rec, scene.client, links)
    rec.log(YAW_ENTITY, rr.Scalars(info["score"]))
    while True:
        action = policy(observation)
        observation, reward, terminated, truncated, info = env.step(action)
        step += 1
        total_reward += float(reward)
        rec.set_time(STEP_TIMELINE, sequence=step)
        rec.set_time(TIME_TIMELINE, duration=step * ACTION_TIME)
        _log_poses(rec, scene.client, links)
        rec.log(YAW_ENTITY, rr.Scalars(info["score"]))
        rec.log(REWARD_ENTITY, rr.Scalars(reward))
        rec.log(ACTION_ENTITY, rr.Scalars(np.asarray(action, dtype=np.float64)))
        if terminated or truncated:
            return RolloutSummary(float(info["score"]), total_reward, step)
