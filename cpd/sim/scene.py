"""The scene: four spring fingers, a palm, a plane above and one object.

``Scene`` owns one PyBullet physics client and every body in it. All PyBullet
calls name that client, so several scenes can live in one process. The hot
path (``advance``) does one joint read and one torque write per finger and
substep.
"""

from __future__ import annotations

import contextlib
import glob
import operator
import os
import shutil
import sys
import tempfile
import weakref
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from cpd.sim.bullet import pybullet as p
from cpd.sim.finger import FingerDefinition, finger_urdf
from cpd.sim.objects import ObjectSpec
from cpd.store.provenance import process_alive

GRAVITY = (0.0, 0.0, 196.2)  # world scale 20, hand inverted: "down" is +z
N_FINGERS = 4
FINGER_BASES = ((0.0, -0.7, 0.0), (0.7, 0.0, 0.0), (0.0, 0.7, 0.0), (-0.7, 0.0, 0.0))
FINGER_SPLAY_DEG = 15.0
PALM_CENTRE = (0.0, 0.0, 1.25)
PALM_RADIUS, PALM_LENGTH, PALM_MASS, PALM_FRICTION = 0.4, 1.0, 1.5, 0.15
# The authors' plane: its origin at z = 12.8 with a 10-thick collision box below,
# so the surface the object meets is at z = 2.8.
PLANE_ORIGIN_Z, PLANE_THICKNESS, PLANE_FRICTION = 12.8, 10.0, 1.0
OBJECT_SPAWN = (0.0, 0.0, 2.25)
FINGER_FRICTION, FINGER_RESTITUTION = 3.0, 0.7

_PALM_URDF = (
    '<robot name="palm"><link name="palm">'
    f'<visual><geometry><cylinder length="{PALM_LENGTH}" radius="{PALM_RADIUS}"/></geometry>'
    '<material name="grey"><color rgba="0.5 0.5 1 1"/></material></visual>'
    f'<collision><geometry><cylinder length="{PALM_LENGTH}" radius="{PALM_RADIUS}"/>'
    "</geometry></collision>"
    f'<inertial><mass value="{PALM_MASS}"/>'
    '<inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/></inertial>'
    "</link></robot>"
)
_PLANE_URDF = (
    '<robot name="plane"><link name="plane">'
    f'<contact><lateral_friction value="{PLANE_FRICTION}"/></contact>'
    '<inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/>'
    "</inertial>"
    f'<collision><origin xyz="0 0 {-PLANE_THICKNESS / 2}"/>'
    f'<geometry><box size="200 200 {PLANE_THICKNESS}"/></geometry></collision>'
    "</link></robot>"
)


@contextlib.contextmanager
def _silenced_stdout() -> Iterator[None]:
    """Silence C-level stdout: PyBullet's URDF merger prints a line per link."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


_PREFIX = "cpd-sim-"


def _remove_orphans() -> None:
    """Remove scene directories of processes that no longer run (killed with -9)."""
    for path in glob.glob(os.path.join(tempfile.gettempdir(), f"{_PREFIX}*-*")):
        pid = os.path.basename(path)[len(_PREFIX) :].split("-", 1)[0]
        if pid.isdigit() and not process_alive(int(pid)):
            shutil.rmtree(path, ignore_errors=True)


class _UrdfFiles:
    """The scene's URDF texts as files in one private temporary directory.

    PyBullet only loads URDF from files. The files are written once per scene
    (every reset rebuilds the world from them) into a directory no other
    process shares, removed when the scene closes or is garbage-collected, so
    nothing is left in ``/tmp`` and nothing is written into the package.
    """

    def __init__(self, texts: dict[str, str]) -> None:
        _remove_orphans()
        self.directory = tempfile.mkdtemp(prefix=f"{_PREFIX}{os.getpid()}-")
        self._cleanup = weakref.finalize(self, shutil.rmtree, self.directory, True)
        self.paths: dict[str, str] = {}
        for name, text in texts.items():
            path = os.path.join(self.directory, f"{name}.urdf")
            with open(path, "w", encoding="utf-8") as handle:
                handle.write(text)
            self.paths[name] = path

    def file(self, name: str) -> str:
        return os.path.join(self.directory, name)

    def remove(self) -> None:
        self._cleanup()


@dataclass(frozen=True)
class ObjectPose:
    """Object base position (world units) and roll, pitch, yaw (radians)."""

    position: np.ndarray  # (3,)
    rpy: np.ndarray  # (3,)


class Scene:
    """One physics client holding the hand and one object (or none: free space).

    ``rebuild`` empties the world (``resetSimulation``) and loads every body
    again in its load order: the same bits as a new client. ``snapshot`` saves
    the whole simulation state; ``restore`` rebuilds, then restores it.
    Restoring into the living world would keep the solver's contact manifolds
    and broadphase pair order from whatever ran before, and the dynamics are
    chaotic enough that this changes rollouts (measured: rect 10.98 deg fresh
    vs 3.81 deg after one random episode). ``visuals`` loads the bodies' visual
    shapes (``getVisualShapeData``, for recordings); the dynamics are the same.
    """

    def __init__(
        self,
        obj: ObjectSpec | None,
        bullet_time_step: float,
        finger: FingerDefinition | None = None,
        solver_iterations: int | None = None,
        visuals: bool = False,
    ) -> None:
        self.finger = finger or FingerDefinition()
        self.object_spec = obj
        self.bullet_time_step = bullet_time_step
        self.solver_iterations = solver_iterations
        texts = {"plane": _PLANE_URDF, "finger": finger_urdf(self.finger), "palm": _PALM_URDF}
        if obj is not None:
            texts["object"] = obj.urdf()
        self._files = _UrdfFiles(texts)
        self._snapshot: str | None = None
        self.client = p.connect(p.DIRECT)
        # A DIRECT client turns every visual shape (or, lacking one, every
        # collision shape) into a TinyRenderer mesh at load time: 80% of a
        # rebuild. Neither takes part in the dynamics (same bits without them).
        self._load_flags = 0
        if not visuals:
            p.configureDebugVisualizer(p.COV_ENABLE_TINY_RENDERER, 0, physicsClientId=self.client)
            self._load_flags = p.URDF_IGNORE_VISUAL_SHAPES
        self._build()

    def _build(self) -> None:
        """Set the physics parameters and load every body into the (empty) world."""
        c = self.client
        urdf = self._files.paths
        p.setGravity(*GRAVITY, physicsClientId=c)
        p.setPhysicsEngineParameter(enableConeFriction=1, physicsClientId=c)
        p.setTimeStep(self.bullet_time_step, physicsClientId=c)
        if self.solver_iterations is not None:  # opt-in speed preset; PyBullet's default is 50
            p.setPhysicsEngineParameter(
                numSolverIterations=self.solver_iterations, physicsClientId=c
            )

        # Load order follows the authors' environment: the solver's constraint
        # order depends on it, and the contact dynamics are chaotic.
        with _silenced_stdout():  # PyBullet's URDF merger prints a line per link
            self.plane_id = p.loadURDF(
                urdf["plane"],
                basePosition=(0, 0, PLANE_ORIGIN_Z),
                flags=self._load_flags,
                physicsClientId=c,
            )
            p.changeDynamics(self.plane_id, -1, lateralFriction=PLANE_FRICTION, physicsClientId=c)
            flags = p.URDF_MAINTAIN_LINK_ORDER | p.URDF_MERGE_FIXED_LINKS | self._load_flags
            self.finger_ids: list[int] = []
            for base, yaw_deg in zip(FINGER_BASES, (0.0, 90.0, 180.0, 270.0), strict=True):
                orientation = p.getQuaternionFromEuler(
                    np.deg2rad([FINGER_SPLAY_DEG, 0.0, yaw_deg]).tolist()
                )
                body = p.loadURDF(
                    urdf["finger"],
                    basePosition=base,
                    baseOrientation=orientation,
                    useFixedBase=1,
                    flags=flags,
                    physicsClientId=c,
                )
                self.finger_ids.append(body)
            self._configure_fingers()
            self.object_id = -1
            if self.object_spec is not None:
                self.object_id = p.loadURDF(
                    urdf["object"],
                    basePosition=OBJECT_SPAWN,
                    baseOrientation=(0, 0, 0, 1),
                    flags=self._load_flags,
                    physicsClientId=c,
                )
                # Only the base link gets the object friction, as in the authors' code:
                # the cross's second bar keeps PyBullet's default (0.5).
                p.changeDynamics(
                    self.object_id,
                    -1,
                    lateralFriction=self.object_spec.lateral_friction,
                    physicsClientId=c,
                )
            self.palm_id = p.loadURDF(
                urdf["palm"], basePosition=PALM_CENTRE, flags=self._load_flags, physicsClientId=c
            )
        p.createConstraint(
            self.palm_id,
            -1,
            -1,
            -1,
            p.JOINT_FIXED,
            (0, 0, 0),
            (0, 0, 0),
            PALM_CENTRE,
            physicsClientId=c,
        )
        p.changeDynamics(self.palm_id, -1, lateralFriction=PALM_FRICTION, physicsClientId=c)

    def _configure_fingers(self) -> None:
        c = self.client
        n_joints = p.getNumJoints(self.finger_ids[0], physicsClientId=c)
        if n_joints != self.finger.n_joints:
            raise RuntimeError(
                f"finger has {n_joints} joints after merging, expected {self.finger.n_joints}"
            )
        self.joint_indices = list(range(n_joints))
        axis_of_joint = [self.finger.joint_axis_index(j) for j in self.joint_indices]
        self.stiffness = np.array([self.finger.axes[a].stiffness for a in axis_of_joint])
        self._stiffness_list = self.stiffness.tolist()
        friction = [self.finger.axes[a].friction_force for a in axis_of_joint]
        for body in self.finger_ids:
            # A zero-velocity motor with a small force limit acts as Coulomb
            # joint friction; TORQUE_CONTROL below adds to it, it does not replace it.
            p.setJointMotorControlArray(
                body, self.joint_indices, p.VELOCITY_CONTROL, forces=friction, physicsClientId=c
            )
        for body in self.finger_ids:
            for link in self.joint_indices:
                p.changeDynamics(
                    body,
                    link,
                    lateralFriction=FINGER_FRICTION,
                    restitution=FINGER_RESTITUTION,
                    physicsClientId=c,
                )
        #: column of the 8-vector of axis torques that drives each (finger, joint)
        self.torque_column = np.array(
            [[2 * f + a for a in axis_of_joint] for f in range(N_FINGERS)], dtype=np.intp
        )

    # -- the hot path ---------------------------------------------------------------

    def advance(self, axis_torques: np.ndarray) -> None:
        """Run one physics substep per row of ``axis_torques`` (n_substeps, 8).

        Each joint gets its spring torque ``-k q`` plus the torque of its axis;
        PyBullet clears applied torques after every step, so this runs per
        substep. This loop is most of the time outside ``stepSimulation``, so
        the per-joint arithmetic is ``map`` over 10-element lists (C loops, no
        per-call numpy overhead) and the PyBullet functions are looked up once
        per call.
        """
        c = self.client
        joints = self.joint_indices
        stiffness = self._stiffness_list
        bodies = self.finger_ids
        read, write, step = p.getJointStates, p.setJointMotorControlArray, p.stepSimulation
        torque_control = p.TORQUE_CONTROL
        angle = operator.itemgetter(0)
        for drive in axis_torques[:, self.torque_column].tolist():
            for body, finger_drive in zip(bodies, drive, strict=True):
                springs = map(operator.mul, stiffness, map(angle, read(body, joints, c)))
                forces = list(map(operator.sub, finger_drive, springs))
                write(body, joints, torque_control, forces=forces, physicsClientId=c)
            step(physicsClientId=c)

    # -- state ----------------------------------------------------------------------

    def object_pose(self) -> ObjectPose:
        position, orientation = p.getBasePositionAndOrientation(
            self.object_id, physicsClientId=self.client
        )
        rpy = p.getEulerFromQuaternion(orientation, physicsClientId=self.client)
        return ObjectPose(np.array(position), np.array(rpy))

    def object_velocity(self) -> np.ndarray:
        linear, _ = p.getBaseVelocity(self.object_id, physicsClientId=self.client)
        return np.array(linear)

    def set_object_pose(self, position: Sequence[float], rpy: Sequence[float]) -> None:
        p.resetBasePositionAndOrientation(
            self.object_id,
            list(position),
            p.getQuaternionFromEuler(list(rpy)),
            physicsClientId=self.client,
        )

    def finger_links(self) -> tuple[np.ndarray, np.ndarray]:
        """Centre-of-mass positions and linear velocities of every finger link.

        Returns two arrays of shape (4, n_joints, 3), fingers in base order.
        """
        positions = np.empty((N_FINGERS, len(self.joint_indices), 3))
        velocities = np.empty_like(positions)
        for finger, body in enumerate(self.finger_ids):
            states = p.getLinkStates(
                body, self.joint_indices, computeLinkVelocity=1, physicsClientId=self.client
            )
            positions[finger] = [s[0] for s in states]
            velocities[finger] = [s[6] for s in states]
        return positions, velocities

    def joint_angles(self) -> np.ndarray:
        """Joint angles (radians), shape (4, n_joints)."""
        return np.array(
            [
                [
                    s[0]
                    for s in p.getJointStates(body, self.joint_indices, physicsClientId=self.client)
                ]
                for body in self.finger_ids
            ]
        )

    def snapshot(self) -> None:
        """Save the whole simulation state (to a file of the scene's private directory)."""
        path = self._files.file("snapshot.bullet")
        p.saveBullet(path, physicsClientId=self.client)
        self._snapshot = path

    def rebuild(self) -> None:
        """Empty the world and load it again: what follows depends on nothing before."""
        p.resetSimulation(physicsClientId=self.client)
        self._build()

    def restore(self) -> None:
        """Rebuild the world and restore the snapshot: a state free of any history.

        ``restoreState`` into a fresh world recreates the snapshot's contact
        manifolds in a fixed order, so what follows depends only on the
        snapshot and the actions. It does not recreate every cached contact
        detail of the settled world, so rollouts differ from a freshly settled
        scene's after a few steps (measured against the authors' code).
        """
        if self._snapshot is None:
            raise RuntimeError("restore() needs a snapshot(): nothing was saved")
        self.rebuild()
        p.restoreState(fileName=self._snapshot, physicsClientId=self.client)

    def close(self) -> None:
        if self.client >= 0 and p.isConnected(physicsClientId=self.client):
            p.disconnect(physicsClientId=self.client)
        self.client = -1
        self._files.remove()
