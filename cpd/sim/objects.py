"""The object catalog: what the hand rotates.

Each object is a single rigid body described as URDF text (PyBullet derives
its inertia from the collision shapes, as in the authors' setup). The two mesh
objects use files that ship inside the ``pybullet_data`` package, referenced by
absolute path, so nothing is copied or written into this package.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import pybullet_data

_RGBA = {
    "cube": "0 0.8 0.3 1",
    "rect": "0 0 0.8 1",
    "cross": "0 0 0.8 1",
    "bunny": "0.996 0.510 0.549 1",
    "teddy": "0.898 0 0 1",
    "cylinder": "0.9 0.7 0.1 1",
    "plank": "0.6 0.4 0.2 1",
}


@dataclass(frozen=True)
class Part:
    """One rigid part of an object: a shape with its mass, in the object's frame.

    A multi-part object is a base link plus links fixed to it, exactly as the
    authors' URDFs built the cross; PyBullet derives each link's inertia from
    its own shape, which a single compound link would not reproduce.
    """

    shape: str  # "box", "cylinder" or "mesh"
    size: tuple[float, float, float]  # box extents, (radius, length, unused), or mesh scale
    mass: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mesh_file: str = ""  # file name inside pybullet_data, for meshes


@dataclass(frozen=True)
class ObjectSpec:
    """A catalog entry: the parts and friction of one object."""

    name: str
    parts: tuple[Part, ...]
    lateral_friction: float = 1.2
    #: the stream object a geometry variant stands for: its one-hot slot and colour
    variant_of: str = ""
    #: an object never in the stream: observed with an all-zero one-hot
    unseen: bool = False

    @property
    def identity(self) -> str:
        """The catalog name this object is observed as (itself, or what it is a variant of)."""
        return self.variant_of or self.name

    @property
    def mass(self) -> float:
        return sum(part.mass for part in self.parts)

    def mesh_path(self, part: Part) -> str:
        return os.path.join(pybullet_data.getDataPath(), part.mesh_file)

    def urdf(self) -> str:
        """URDF text: the first part is the base link, the others are fixed to it."""
        links, joints = [], []
        for index, part in enumerate(self.parts):
            origin = f'<origin xyz="{_fmt(part.xyz)}" rpy="{_fmt(part.rpy)}"/>'
            if part.shape == "box":
                geometry = f'<box size="{_fmt(part.size)}"/>'
            elif part.shape == "cylinder":
                geometry = f'<cylinder radius="{part.size[0]}" length="{part.size[1]}"/>'
            else:
                geometry = f'<mesh filename="{self.mesh_path(part)}" scale="{_fmt(part.size)}"/>'
            link = f"{self.name}_{index}"
            links.append(
                f'<link name="{link}"><visual>{origin}<geometry>{geometry}</geometry>'
                f'<material name="{self.name}"><color rgba="{_RGBA[self.identity]}"/></material>'
                f"</visual><collision>{origin}<geometry>{geometry}</geometry></collision>"
                f'<inertial><mass value="{part.mass}"/>'
                '<inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/></inertial>'
                "</link>"
            )
            if index:
                joints.append(
                    f'<joint name="{link}_fixed" type="fixed"><parent link="{self.name}_0"/>'
                    f'<child link="{link}"/></joint>'
                )
        return f'<robot name="{self.name}">' + "".join(links + joints) + "</robot>"


def _fmt(values: tuple[float, ...]) -> str:
    return " ".join(str(v) for v in values)


# The default bunny and teddy are the authors' (somogym's additional_urdfs), since
# the paper's numbers were made with them, although both start interpenetrating:
# at scale 0.8 the bunny is 1.163 tall, more than the 1.05 gap between palm and
# plane, and the teddy's offset (0, -1.56, 0) puts it into the plane.
_BUNNY_SCALE = 0.8
_TEDDY_OFFSET = (0.0, -1.56, 0.0)
# The "-clean" variants start clear. Bunny: scale 0.715 makes it 1.039 tall, the
# offset centres its vertex bounds and puts its top 0.005 below the plane. Teddy:
# the offset puts the centre of its vertex bounds on the palm axis and its top
# 0.01 below the plane at spawn.
_BUNNY_CLEAN_SCALE = 0.715
_BUNNY_CLEAN_OFFSET = (-0.006, 0.007, -0.013)
_TEDDY_CLEAN_OFFSET = (-0.056, -1.651, -0.574)
# The rect's pre-yaw is 0.79 rad, the authors' value (pi/4 rounded), kept for fidelity.
_RECT_YAW = 0.79


def _bunny(name: str, scale: float, offset: tuple[float, float, float]) -> ObjectSpec:
    part = Part(
        "mesh", (scale,) * 3, 0.0001, xyz=offset, rpy=(1.56, 0, -2.36), mesh_file="bunny.obj"
    )
    return ObjectSpec(name, (part,), variant_of="" if name == "bunny" else "bunny")


def _teddy(name: str, offset: tuple[float, float, float]) -> ObjectSpec:
    mesh = "teddy2_VHACD_CHs.obj"
    part = Part("mesh", (1.75,) * 3, 0.01, xyz=offset, rpy=(0, 0, 0.78), mesh_file=mesh)
    return ObjectSpec(name, (part,), variant_of="" if name == "teddy" else "teddy")


CATALOG: dict[str, ObjectSpec] = {
    spec.name: spec
    for spec in (
        _bunny("bunny", _BUNNY_SCALE, (0.0, 0.0, 0.0)),
        ObjectSpec(
            "cross",
            (
                Part("box", (0.25, 2.5, 1.0), 0.001, rpy=(0, 0, _RECT_YAW)),
                Part("box", (2.5, 0.25, 1.0), 0.001, rpy=(0, 0, _RECT_YAW)),
            ),
        ),
        ObjectSpec("cube", (Part("box", (1.0, 1.0, 1.0), 0.01),)),
        ObjectSpec("rect", (Part("box", (0.25, 2.5, 1.0), 0.001, rpy=(0, 0, _RECT_YAW)),)),
        _teddy("teddy", _TEDDY_OFFSET),
    )
}

#: Geometry variants: observed as the object they stand for (same one-hot slot),
#: usable wherever an object name is (env, config, recordings).
VARIANTS: dict[str, ObjectSpec] = {
    spec.name: spec
    for spec in (
        _bunny("bunny-clean", _BUNNY_CLEAN_SCALE, _BUNNY_CLEAN_OFFSET),
        _teddy("teddy-clean", _TEDDY_CLEAN_OFFSET),
    )
}

#: Catalog names in the fixed (alphabetical) order of the observation's one-hot.
OBJECT_NAMES: tuple[str, ...] = tuple(sorted(CATALOG))


#: Objects never in any stream, to test how policies generalise (one-hot all zeros).
UNSEEN: dict[str, ObjectSpec] = {
    spec.name: spec
    for spec in (
        ObjectSpec("cylinder", (Part("cylinder", (0.5, 1.0, 0.0), 0.01),), unseen=True),
        ObjectSpec("plank", (Part("box", (0.5, 1.6, 1.0), 0.005, rpy=(0, 0, 0.4)),), unseen=True),
    )
}
UNSEEN_NAMES: tuple[str, ...] = tuple(sorted(UNSEEN))


def get_object(name: str) -> ObjectSpec:
    """The catalog entry for ``name``; unknown names are an error, never a fallback."""
    try:
        return CATALOG.get(name) or VARIANTS.get(name) or UNSEEN[name]
    except KeyError:
        valid = ", ".join((*OBJECT_NAMES, *VARIANTS, *UNSEEN))
        raise ValueError(f"unknown object {name!r}; valid objects: {valid}") from None


def data_files() -> list[str]:
    """Every mesh file an object of the catalog, its variants or the unseen objects reads.

    Their bytes are part of the environment a result was made in (cache keys).
    """
    specs = (*CATALOG.values(), *VARIANTS.values(), *UNSEEN.values())
    return sorted({spec.mesh_path(part) for spec in specs for part in spec.parts if part.mesh_file})
