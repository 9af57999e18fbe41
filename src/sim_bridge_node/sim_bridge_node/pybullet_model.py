"""The Go2 and the ground as PyBullet bodies: the committed URDF made loadable, the terrains as shapes.

The robot is ``go2_common/model/go2.urdf`` (generated from the MJCF, checked against it by
``tests/unit/go2_common/test_urdf.py``).  PyBullet (3.2.7) reads it with two traps, both
avoided here:

* A link without ``<inertial>`` gets mass 1 kg and unit inertia.  The URDF's frame-only
  links (the four ``<leg>_foot`` and ``imu``, fixed to their parents) would add 5 kg; they
  are removed before loading and their placements kept (``FrameLink``), from which the
  back-end computes the foot and IMU points.
* Without ``URDF_USE_INERTIA_FROM_FILE`` PyBullet recomputes every inertia tensor from the
  collision shapes; the flag keeps the URDF's (= the MJCF's).

A payload is an extra link fixed to ``base_link`` (a solid box of the scene's size, no
collision), as MuJoCo's scene welds a ``payload`` body to the base: changing it means
loading the robot again (``PyBulletGo2Simulator.set_payload``).

Terrain (``go2_common.scene.TerrainConfig``): ``flat`` is the plane z = 0; ``slope`` the
same plane turned by the scene's ground frame; ``uneven`` a height field of the same
heights as MuJoCo's (``scene.generate_heightfield``), which Bullet, too, triangulates
between the grid points.  Frames: world z up; quaternions w-x-y-z unless a name says xyzw
(PyBullet's order).
"""

from __future__ import annotations

import dataclasses
import os
import tempfile
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as pb

from go2_common import scene as scene_mod
from go2_common.rotations import rpy_to_rotation_matrix
from go2_common.urdf import BASE_LINK, GO2_URDF_PATH

#: Name of the payload link (as MuJoCo's scene body).
PAYLOAD_LINK = scene_mod.PAYLOAD_BODY_NAME
#: Flags of every robot load: the URDF's inertias, not ones PyBullet derives from the shapes.
LOAD_FLAGS = pb.URDF_USE_INERTIA_FROM_FILE


@dataclasses.dataclass(frozen=True)
class FrameLink:
    """A massless URDF link fixed to ``parent``: its origin ``offset`` (3,) m and orientation
    ``rotation`` (3, 3) in the parent's link frame."""

    parent: str
    offset: np.ndarray
    rotation: np.ndarray


def _vector(text: str | None) -> np.ndarray:
    return np.array([float(v) for v in (text or "0 0 0").split()])


def _split_frame_links(root: ET.Element) -> dict[str, FrameLink]:
    """Remove the links without ``<inertial>`` (and their fixed joints) from ``root``; return them.

    Raises ValueError for a link without inertial that is not a leaf on a fixed joint (it
    would carry a body PyBullet has to give a mass to).
    """
    massless = {link.get("name") for link in root.findall("link") if link.find("inertial") is None}
    frames: dict[str, FrameLink] = {}
    for joint in root.findall("joint"):
        child = joint.find("child").get("link")
        if child not in massless:
            continue
        if joint.get("type") != "fixed":
            raise ValueError(f"URDF link {child!r} has no <inertial> but moves on a {joint.get('type')} joint")
        origin = joint.find("origin")
        frames[child] = FrameLink(parent=joint.find("parent").get("link"),
                                  offset=_vector(None if origin is None else origin.get("xyz")),
                                  rotation=rpy_to_rotation_matrix(_vector(None if origin is None
                                                                          else origin.get("rpy"))))
        root.remove(joint)
    parents = {joint.find("parent").get("link") for joint in root.findall("joint")}
    if massless - set(frames) or massless & parents:
        raise ValueError(f"URDF links without <inertial> must be fixed leaves: {sorted(massless)}")
    for link in root.findall("link"):
        if link.get("name") in massless:
            root.remove(link)
    return frames


def _payload_elements(mass_kg: float, offset_base, half_size_m) -> list[ET.Element]:
    """A ``payload`` link (a solid box: mass, CoM at the link origin, principal inertia) and
    the fixed joint that puts its origin at ``offset_base`` in ``base_link``."""
    inertia = scene_mod.box_inertia(mass_kg, np.asarray(half_size_m, dtype=float))
    link = ET.Element("link", name=PAYLOAD_LINK)
    inertial = ET.SubElement(link, "inertial")
    ET.SubElement(inertial, "origin", xyz="0 0 0", rpy="0 0 0")
    ET.SubElement(inertial, "mass", value=repr(float(mass_kg)))
    ET.SubElement(inertial, "inertia", ixx=repr(float(inertia[0])), ixy="0", ixz="0",
                  iyy=repr(float(inertia[1])), iyz="0", izz=repr(float(inertia[2])))
    joint = ET.Element("joint", name=f"{PAYLOAD_LINK}_fixed", type="fixed")
    ET.SubElement(joint, "parent", link=BASE_LINK)
    ET.SubElement(joint, "child", link=PAYLOAD_LINK)
    ET.SubElement(joint, "origin", xyz=" ".join(repr(float(v)) for v in offset_base), rpy="0 0 0")
    return [link, joint]


def loadable_urdf(payload_mass_kg: float = 0.0, payload_offset_base=(0.0, 0.0, 0.0),
                  payload_half_size_m=(0.08, 0.06, 0.03)) -> tuple[str, dict[str, FrameLink]]:
    """The Go2 URDF as PyBullet should load it, and the frame-only links taken out of it.

    Args:
        payload_mass_kg: mass of a payload fixed to the base, kg (0: none).
        payload_offset_base: its centre of mass in the base frame, m (3,).
        payload_half_size_m: half extents of its box, m (3,) (its inertia).

    Returns:
        (URDF text, {frame link name: FrameLink}).
    """
    root = ET.fromstring(GO2_URDF_PATH.read_text())
    frames = _split_frame_links(root)
    if payload_mass_kg > 0:
        root.extend(_payload_elements(payload_mass_kg, payload_offset_base, payload_half_size_m))
    return ET.tostring(root, encoding="unicode"), frames


def load_robot(client: int, urdf_text: str) -> int:
    """Load ``urdf_text`` into PyBullet connection ``client`` (base link frame at the world
    origin, floating base, no self-collision); returns the body id."""
    # loadURDF reads files only: a private file, removed once read.
    fd, path = tempfile.mkstemp(suffix=".urdf", prefix="go2_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(urdf_text)
        return pb.loadURDF(path, flags=LOAD_FLAGS, physicsClientId=client)
    finally:
        os.unlink(path)


def xyzw(quat_wxyz) -> list[float]:
    """A w-x-y-z quaternion in PyBullet's order x-y-z-w."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    return [x, y, z, w]


def build_ground(client: int, terrain: scene_mod.TerrainConfig) -> int:
    """The ground of ``terrain`` as a static body (mass 0) of connection ``client``; its
    friction is ``terrain.friction`` (set again with ``changeDynamics``).  Returns the body id."""
    if terrain.kind == "uneven":
        heights, half = scene_mod.generate_heightfield(terrain)  # [row = y, col = x]
        n_y, n_x = heights.shape
        spacing = 2.0 * half / (n_x - 1)
        # Bullet takes the samples x fastest (row-major [y, x] as generated) and centres the
        # field on the middle of its height range: the body sits there so heights stay world z.
        shape = pb.createCollisionShape(pb.GEOM_HEIGHTFIELD, meshScale=[spacing, spacing, 1.0],
                                        heightfieldData=heights.ravel().tolist(),
                                        numHeightfieldRows=n_x, numHeightfieldColumns=n_y,
                                        physicsClientId=client)
        position, orientation = [0.0, 0.0, 0.5 * float(heights.min() + heights.max())], [0.0, 0.0, 0.0, 1.0]
    else:
        shape = pb.createCollisionShape(pb.GEOM_PLANE, planeNormal=[0.0, 0.0, 1.0], physicsClientId=client)
        _, quat = scene_mod.ground_frame(terrain)  # identity on flat ground
        position, orientation = [0.0, 0.0, 0.0], xyzw(quat)
    ground = pb.createMultiBody(baseMass=0.0, baseCollisionShapeIndex=shape, basePosition=position,
                                baseOrientation=orientation, physicsClientId=client)
    pb.changeDynamics(ground, -1, lateralFriction=float(terrain.friction), spinningFriction=0.0,
                      rollingFriction=0.0, restitution=0.0, physicsClientId=client)
    return ground
