"""A small stand-in for ROS 2's ``robot_state_publisher`` (the PyPI ROS wheels lack it).

Like the original (ros/robot_state_publisher, Jazzy) it takes a URDF in its
``robot_description`` parameter (default: the Go2's, ``go2_common/model/go2.urdf``) and

* publishes it on ``/robot_description`` (std_msgs/String, transient local), where RViz
  and Foxglove read the robot model;
* publishes the fixed joints' transforms once on ``/tf_static`` (transient local);
* turns each ``/joint_states`` (sensor_msgs/JointState, by joint name) into the moving
  joints' transforms parent link -> child link on ``/tf``.

What it leaves out: ``continuous``/``prismatic``/``floating`` joints (the Go2 has only
revolute and fixed ones: any other type is a clear error), mimic joints, the
``frame_prefix`` and ``publish_frequency`` parameters, and live changes of the URDF.
The transform math (``JointTransforms``) is ROS-free and unit-tested against
pinocchio's forward kinematics of the same URDF.
"""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET

import numpy as np

from go2_common.rotations import rotation_matrix_to_quaternion, rpy_to_rotation_matrix


class UrdfError(ValueError):
    """A URDF this publisher cannot use (malformed, or a joint type it does not handle)."""


@dataclasses.dataclass(frozen=True)
class UrdfJoint:
    name: str
    kind: str  #: "revolute" or "fixed"
    parent: str
    child: str
    origin_xyz: np.ndarray  #: (3,) child joint frame in the parent link, m
    origin_rot: np.ndarray  #: (3, 3) its orientation
    axis: np.ndarray  #: (3,) unit rotation axis in the joint frame


def _floats(text: str | None, count: int, default: float = 0.0) -> np.ndarray:
    if text is None:
        return np.full(count, default)
    values = [float(v) for v in text.split()]
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise UrdfError(f"expected {count} finite numbers, got {text!r}")
    return np.array(values)


def parse_joints(urdf: str) -> list[UrdfJoint]:
    """The joints of a URDF (revolute and fixed only; others raise ``UrdfError``)."""
    try:
        root = ET.fromstring(urdf)
    except ET.ParseError as exc:
        raise UrdfError(f"the URDF is not valid XML: {exc}") from None
    if root.tag != "robot":
        raise UrdfError(f"the URDF's root element is <{root.tag}>, not <robot>")
    joints = []
    for element in root.findall("joint"):
        name, kind = element.get("name", ""), element.get("type", "")
        if kind not in ("revolute", "fixed"):
            raise UrdfError(f"joint {name!r}: type {kind!r} is not supported (revolute and fixed only)")
        parent, child = element.find("parent"), element.find("child")
        if parent is None or child is None:
            raise UrdfError(f"joint {name!r} needs <parent> and <child>")
        origin = element.find("origin")
        xyz = _floats(None if origin is None else origin.get("xyz"), 3)
        rpy = _floats(None if origin is None else origin.get("rpy"), 3)
        axis_element = element.find("axis")
        axis = _floats(None if axis_element is None else axis_element.get("xyz"), 3, 0.0)
        if axis_element is None:
            axis = np.array([1.0, 0.0, 0.0])  # the URDF default
        norm = float(np.linalg.norm(axis))
        if kind == "revolute" and norm < 1e-12:
            raise UrdfError(f"joint {name!r}: zero rotation axis")
        joints.append(UrdfJoint(name, kind, parent.get("link", ""), child.get("link", ""), xyz,
                                rpy_to_rotation_matrix(rpy), axis / norm if norm > 0 else axis))
    return joints


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rotation matrix of ``angle`` rad about the unit ``axis`` (Rodrigues)."""
    x, y, z = axis
    c, s = math.cos(angle), math.sin(angle)
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


class JointTransforms:
    """Parent -> child transforms of a URDF's joints."""

    def __init__(self, urdf: str) -> None:
        self.joints = parse_joints(urdf)
        self.moving = {j.name: j for j in self.joints if j.kind == "revolute"}
        self.fixed = [j for j in self.joints if j.kind == "fixed"]

    @staticmethod
    def transform(joint: UrdfJoint, angle: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(translation (3,), quaternion w, x, y, z) of ``joint.child`` in ``joint.parent``."""
        rot = joint.origin_rot if joint.kind == "fixed" else joint.origin_rot @ _axis_rotation(joint.axis, angle)
        return joint.origin_xyz.copy(), rotation_matrix_to_quaternion(rot)

    def moving_transforms(self, names, positions) -> list[tuple[UrdfJoint, np.ndarray, np.ndarray]]:
        """(joint, translation, quaternion) for each named moving joint with a finite position;
        unknown names and NaN positions are skipped (a JointState may carry other joints)."""
        out = []
        for name, position in zip(names, positions):
            joint = self.moving.get(name)
            if joint is not None and math.isfinite(position):
                out.append((joint, *self.transform(joint, float(position))))
        return out


def main(args=None) -> None:
    from go2_tools._robot_state_publisher_node import run  # noqa: PLC0415 (rclpy)

    run(args)


if __name__ == "__main__":
    main()
