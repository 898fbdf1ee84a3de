"""The soft finger: a small definition turned into a PyBullet multibody.

A soft finger is approximated as a chain of rigid links joined by revolute
spring joints with alternating axes (flexion, adduction), the SoMo way. The
definition below is turned into URDF text whose structure follows the authors'
generator (fixed "helper" cylinders that round the link ends, merged into the
proximal segment by ``URDF_MERGE_FIXED_LINKS``), because where PyBullet puts the
merged masses and how it derives inertia from the merged collision shapes shapes
the (chaotic) dynamics. Units are world units (scale 20), masses unscaled.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]


@dataclass(frozen=True)
class JointAxis:
    """One family of joints (every other joint of the finger)."""

    axis: Vec3
    stiffness: float  # torque per radian (world scale)
    neutral_axis_offset: Vec3 = (0.0, 0.0, 0.0)
    friction_force: float = 0.4  # max force of the zero-velocity motor (Coulomb friction)


@dataclass(frozen=True)
class FingerDefinition:
    """Geometry and stiffness of one finger (docs/design.md, "The hand")."""

    n_joints: int = 10
    link_size: Vec3 = (0.46, 0.34, 0.2)  # x, y, z; z is the length along the finger
    link_mass: float = 0.00294
    link_inertia: float = 0.0152488  # written to the URDF; PyBullet recomputes it
    base_size: Vec3 = (0.64, 0.64, 0.2)
    base_mass: float = 0.6
    tip_radius: float = 0.3
    tip_mass: float = 0.015
    tip_offset: Vec3 = (0.0, 0.1, -0.2)
    joint_limit: float = 3.141592
    joint_effort: float = 100.0
    joint_velocity: float = 3.0
    axes: tuple[JointAxis, ...] = field(
        default_factory=lambda: (
            JointAxis(axis=(1.0, 0.0, 0.0), stiffness=87.4286, neutral_axis_offset=(0, 0.12, 0)),
            JointAxis(axis=(0.0, 1.0, 0.0), stiffness=414.857),
        )
    )

    def joint_axis_index(self, joint: int) -> int:
        """Which axis family drives joint ``joint`` (0-based, from the base)."""
        return joint % len(self.axes)


_ZERO: Vec3 = (0.0, 0.0, 0.0)


def _fmt(values: tuple[float, ...] | list[float]) -> str:
    return " ".join(str(v) for v in values)


def _add(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec3, b: Vec3) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _add_link(
    robot: ET.Element,
    name: str,
    geometry: tuple[str, dict[str, str]],
    xyz: Vec3,
    rpy: Vec3,
    mass: float,
    inertia: float,
    rgba: str,
) -> None:
    link = ET.SubElement(robot, "link", {"name": name})
    origin = {"xyz": _fmt(xyz), "rpy": _fmt(rpy)}
    for tag in ("visual", "collision"):
        element = ET.SubElement(link, tag)
        ET.SubElement(element, "origin", origin)
        ET.SubElement(ET.SubElement(element, "geometry"), geometry[0], geometry[1])
        if tag == "visual":
            material = ET.SubElement(element, "material", {"name": f"{name}_material"})
            ET.SubElement(material, "color", {"rgba": rgba})
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "mass", {"value": str(mass)})
    moments = {"ixx": inertia, "ixy": 0, "ixz": 0, "iyy": inertia, "iyz": 0, "izz": inertia}
    ET.SubElement(inertial, "inertia", {k: str(v) for k, v in moments.items()})
    ET.SubElement(inertial, "origin", origin)


def _add_joint(
    robot: ET.Element,
    name: str,
    parent: str,
    child: str,
    xyz: Vec3,
    axis: JointAxis | None,
    finger: FingerDefinition,
) -> None:
    kind = "fixed" if axis is None else "revolute"
    joint = ET.SubElement(robot, "joint", {"name": name, "type": kind})
    ET.SubElement(joint, "parent", {"link": parent})
    ET.SubElement(joint, "child", {"link": child})
    ET.SubElement(joint, "origin", {"xyz": _fmt(xyz), "rpy": _fmt(_ZERO)})
    if axis is not None:
        ET.SubElement(joint, "axis", {"xyz": _fmt(axis.axis)})
        limits = {
            "lower": str(-finger.joint_limit),
            "upper": str(finger.joint_limit),
            "effort": str(finger.joint_effort),
            "velocity": str(finger.joint_velocity),
        }
        ET.SubElement(joint, "limit", limits)


def _box(size: Vec3) -> tuple[str, dict[str, str]]:
    return "box", {"size": _fmt(size)}


def finger_urdf(finger: FingerDefinition) -> str:
    """URDF text of one finger: base, ``n_joints`` spring segments, fingertip.

    Segment 0 is a half-height link fixed to the base; segments 1..n each sit on
    a revolute joint; the last one is half-height too and carries the tip. Each
    revolute joint gets a fixed helper cylinder on its proximal segment, turned
    along the joint axis, which rounds the link ends into a stadium.
    """
    robot = ET.Element("robot", {"name": "finger"})
    width, depth, length = finger.link_size
    purple, white, green = "0.537 0.408 0.690 1", "0.8 0.8 0.8 1", "0.1 0.8 0.1 1"
    base_h = finger.base_size[2]
    _add_link(
        robot,
        "base",
        _box(finger.base_size),
        (0.0, 0.0, base_h / 2),
        _ZERO,
        finger.base_mass,
        1.0,
        green,
    )

    parent, parent_height, parent_offset = "base", base_h, _ZERO
    for segment in range(finger.n_joints + 1):
        height = length * 0.5 if segment in (0, finger.n_joints) else length
        axis = None if segment == 0 else finger.axes[finger.joint_axis_index(segment - 1)]
        offset = _ZERO if axis is None else axis.neutral_axis_offset
        name = f"seg{segment}"
        _add_link(
            robot,
            name,
            _box((width, depth, height)),
            _sub((0.0, 0.0, height / 2.0), offset),
            _ZERO,
            finger.link_mass,
            finger.link_inertia,
            purple,
        )
        joint_xyz = _sub(_add((0.0, 0.0, parent_height), offset), parent_offset)
        _add_joint(robot, f"{parent}_to_{name}", parent, name, joint_xyz, axis, finger)
        if axis is not None:
            if axis.axis == (1.0, 0.0, 0.0):
                cylinder, rpy = (width, depth / 2.0), (0.0, -math.pi / 2, 0.0)
            else:
                cylinder, rpy = (depth, width / 2.0), (-math.pi / 2, 0.0, 0.0)
            helper = f"{name}_round"
            _add_link(
                robot,
                helper,
                ("cylinder", {"length": str(cylinder[0]), "radius": str(cylinder[1])}),
                _ZERO,
                rpy,
                finger.link_mass / 1000.0,
                finger.link_inertia / 1000.0,
                purple,
            )
            helper_xyz = _sub((0.0, 0.0, parent_height), parent_offset)
            _add_joint(robot, f"{parent}_to_{helper}", parent, helper, helper_xyz, None, finger)
        parent, parent_height, parent_offset = name, height, offset

    tip_xyz = _add((0.0, 0.0, finger.tip_radius), finger.tip_offset)
    _add_link(
        robot,
        "tip",
        ("sphere", {"radius": str(finger.tip_radius)}),
        tip_xyz,
        _ZERO,
        finger.tip_mass,
        0.10944,
        white,
    )
    _add_joint(
        robot,
        f"{parent}_to_tip",
        parent,
        "tip",
        _sub((0.0, 0.0, parent_height), parent_offset),
        None,
        finger,
    )
    return ET.tostring(robot, encoding="unicode")
