"""The Go2 as URDF, generated from the project's MJCF (one source of truth: ``model/go2.xml``).

For the ROS side (``/robot_description``, RViz, Foxglove) and for engines that read
URDF (pybullet).  Generated from the *compiled* MuJoCo model, so MJCF defaults and
classes are already resolved:

* links: ``base_link`` (the MJCF body ``base``, REP 105's name), then each leg's
  ``<leg>_hip``, ``<leg>_thigh``, ``<leg>_calf``; fixed ``<leg>_foot`` links at the
  foot centres and an ``imu`` link at the IMU site;
* revolute joints ``<leg>_<part>_joint`` with the MJCF's origin (body position and
  orientation in the parent), axis, range, damping, dry friction, the actuator's
  force range as ``effort`` and ``constants.JOINT_VELOCITY_LIMIT`` as ``velocity``;
* inertials: mass, centre of mass, principal moments with the principal axes as the
  inertial frame's rpy;
* collision = visual geometry: the MJCF primitives; a capsule (URDF has none) becomes
  a cylinder of the same radius and length between its end centres plus a sphere at
  each end.

The MuJoCo free joint is not part of the URDF (a floating base is implicit).
``tests/unit/go2_common/test_urdf.py`` checks masses, limits and foot positions
against MuJoCo and that the committed ``model/go2.urdf`` is current
(``python3 -m go2_common.urdf > src/go2_common/go2_common/model/go2.urdf``).
"""

from __future__ import annotations

import sys
from pathlib import Path
from xml.sax.saxutils import quoteattr

import mujoco
import numpy as np

from go2_common import constants as C
from go2_common.rotations import quaternion_to_rotation_matrix, rotation_matrix_to_rpy

#: The committed URDF (regenerate with ``python3 -m go2_common.urdf``).
GO2_URDF_PATH = Path(__file__).resolve().parent / "model" / "go2.urdf"
#: MJCF body name of the floating base -> URDF link name.
BASE_LINK = "base_link"
_MJCF_BASE = "base"


def _num(x: float) -> str:
    """Numbers as the shortest text that round-trips (stable, diff-friendly output)."""
    value = float(x)
    return "0" if value == 0.0 else repr(value)


def _vec(values) -> str:
    return " ".join(_num(v) for v in values)


def _rpy(quat_wxyz) -> str:
    return _vec(rotation_matrix_to_rpy(quaternion_to_rotation_matrix(np.asarray(quat_wxyz, dtype=float))))


def _link_name(model: mujoco.MjModel, body: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)
    return BASE_LINK if name == _MJCF_BASE else name


def _geometry(model: mujoco.MjModel, geom: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """(URDF geometry element, position, quaternion wxyz) in the body frame for one geom."""
    kind, size = model.geom_type[geom], model.geom_size[geom]
    pos, quat = model.geom_pos[geom].copy(), model.geom_quat[geom].copy()
    if kind == mujoco.mjtGeom.mjGEOM_BOX:
        return [(f'<box size="{_vec(2.0 * size)}"/>', pos, quat)]
    if kind == mujoco.mjtGeom.mjGEOM_SPHERE:
        return [(f'<sphere radius="{_num(size[0])}"/>', pos, quat)]
    if kind == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return [(f'<cylinder radius="{_num(size[0])}" length="{_num(2.0 * size[1])}"/>', pos, quat)]
    if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
        axis = quaternion_to_rotation_matrix(quat)[:, 2]
        ends = [pos + size[1] * axis, pos - size[1] * axis]
        parts = [(f'<cylinder radius="{_num(size[0])}" length="{_num(2.0 * size[1])}"/>', pos, quat)]
        parts += [(f'<sphere radius="{_num(size[0])}"/>', end, np.array([1.0, 0.0, 0.0, 0.0])) for end in ends]
        return parts
    raise ValueError(f"geom {geom}: MJCF geom type {kind} has no URDF primitive")


def _link(model: mujoco.MjModel, body: int) -> list[str]:
    name = _link_name(model, body)
    lines = [f"  <link name={quoteattr(name)}>",
             "    <inertial>",
             f'      <origin xyz="{_vec(model.body_ipos[body])}" rpy="{_rpy(model.body_iquat[body])}"/>',
             f'      <mass value="{_num(model.body_mass[body])}"/>',
             '      <inertia ixx="{}" ixy="0" ixz="0" iyy="{}" iyz="0" izz="{}"/>'.format(
                 *(_num(v) for v in model.body_inertia[body])),
             "    </inertial>"]
    for geom in range(model.ngeom):
        if model.geom_bodyid[geom] != body:
            continue
        rgba = np.round(model.geom_rgba[geom].astype(float), 4)
        for part, (element, pos, quat) in enumerate(_geometry(model, geom)):
            origin = f'<origin xyz="{_vec(pos)}" rpy="{_rpy(quat)}"/>'
            lines += ["    <visual>", f"      {origin}", f"      <geometry>{element}</geometry>",
                      f'      <material name="{name}_{geom}_{part}"><color rgba="{_vec(rgba)}"/></material>',
                      "    </visual>",
                      "    <collision>", f"      {origin}", f"      <geometry>{element}</geometry>",
                      "    </collision>"]
    lines.append("  </link>")
    return lines


def _fixed_link(name: str, parent: str, pos) -> list[str]:
    return [f"  <link name={quoteattr(name)}/>",
            f"  <joint name={quoteattr(name + '_fixed')} type=\"fixed\">",
            f"    <parent link={quoteattr(parent)}/>", f"    <child link={quoteattr(name)}/>",
            f'    <origin xyz="{_vec(pos)}" rpy="0 0 0"/>', "  </joint>"]


def urdf_from_model(model: mujoco.MjModel, robot_name: str = "go2") -> str:
    """URDF text of ``model`` (the Go2 MJCF compiled by MuJoCo; see the module docstring)."""
    lines = ['<?xml version="1.0"?>',
             "<!-- Generated by go2_common.urdf from go2_common/model/go2.xml; do not edit. -->",
             f"<robot name={quoteattr(robot_name)}>"]
    for body in range(1, model.nbody):  # 0 is the world
        lines += _link(model, body)
        parent = model.body_parentid[body]
        if parent == 0:
            continue  # the floating base
        joints = [j for j in range(model.njnt) if model.jnt_bodyid[j] == body]
        if len(joints) != 1 or model.jnt_type[joints[0]] != mujoco.mjtJoint.mjJNT_HINGE:
            raise ValueError(f"body {_link_name(model, body)}: expected one hinge joint, got {joints}")
        joint = joints[0]
        dof = model.jnt_dofadr[joint]
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
        actuators = [a for a in range(model.nu) if model.actuator_trnid[a, 0] == joint]
        effort = (float(np.max(np.abs(model.actuator_forcerange[actuators[0]]))) if actuators
                  and model.actuator_forcelimited[actuators[0]] else
                  float(np.max(np.abs(model.actuator_ctrlrange[actuators[0]]))) if actuators else 0.0)
        low, high = model.jnt_range[joint]
        lines += [f"  <joint name={quoteattr(name)} type=\"revolute\">",
                  f"    <parent link={quoteattr(_link_name(model, parent))}/>",
                  f"    <child link={quoteattr(_link_name(model, body))}/>",
                  f'    <origin xyz="{_vec(model.body_pos[body] + model.jnt_pos[joint])}" '
                  f'rpy="{_rpy(model.body_quat[body])}"/>',
                  f'    <axis xyz="{_vec(model.jnt_axis[joint])}"/>',
                  f'    <limit lower="{_num(low)}" upper="{_num(high)}" effort="{_num(effort)}" '
                  f'velocity="{_num(C.JOINT_VELOCITY_LIMIT)}"/>',
                  f'    <dynamics damping="{_num(model.dof_damping[dof])}" '
                  f'friction="{_num(model.dof_frictionloss[dof])}"/>',
                  "  </joint>"]
    for leg in C.LEG_NAMES:
        site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot")
        lines += _fixed_link(f"{leg}_foot", _link_name(model, model.site_bodyid[site]), model.site_pos[site])
    imu = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "imu")
    lines += _fixed_link("imu", _link_name(model, model.site_bodyid[imu]), model.site_pos[imu])
    lines.append("</robot>")
    return "\n".join(lines) + "\n"


def go2_urdf() -> str:
    """The URDF of the packaged Go2 MJCF (the robot alone: no ground, no payload)."""
    from go2_common.scene import GO2_MJCF_PATH  # noqa: PLC0415

    return urdf_from_model(mujoco.MjModel.from_xml_path(str(GO2_MJCF_PATH)))


if __name__ == "__main__":
    sys.stdout.write(go2_urdf())
