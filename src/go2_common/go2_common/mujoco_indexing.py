"""Name-based index maps from a compiled Go2 MjModel to motor-order arrays.

MuJoCo orders qpos/qvel by the body tree; this project orders joints in Unitree
motor order (FR, FL, RR, RL) x (hip, thigh, calf).  The robot MJCF happens to list
bodies in motor order, but code must not rely on that: use these maps, which look
every element up by name, so one conversion point serves the whole project.

Base state layout in MuJoCo (free joint):
* ``qpos[base_qpos_adr : +7]`` = base origin position in world (m, 3) then the
  orientation quaternion world <- base, **w-x-y-z** (4).
* ``qvel[base_qvel_adr : +6]`` = base origin linear velocity in **world** (m/s, 3)
  then angular velocity in the **base** frame (rad/s, 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from go2_common import constants as C
from go2_common import scene


def actuator_name(joint_name: str) -> str:
    """MJCF motor name of a joint: ``FR_hip_joint`` -> ``FR_hip_motor``."""
    return joint_name.removesuffix("_joint") + "_motor"


@dataclass(frozen=True)
class Go2Indices:
    """Index maps; every per-joint array has shape (12,) in motor order, per-foot (4,) in leg order."""

    base_body_id: int
    #: Address of the base free joint in qpos (7 entries: pos xyz, quat wxyz).
    base_qpos_adr: int
    #: Address of the base free joint in qvel (6: world linear, body angular velocity).
    base_qvel_adr: int
    joint_ids: np.ndarray
    joint_qpos_adr: np.ndarray
    joint_qvel_adr: np.ndarray
    actuator_ids: np.ndarray
    #: sensordata addresses of the jointpos (rad), jointvel (rad/s) and
    #: jointactuatorfrc (N m) sensors.
    sensor_joint_pos: np.ndarray
    sensor_joint_vel: np.ndarray
    sensor_joint_torque: np.ndarray
    #: sensordata slices of the IMU: quaternion world <- imu (w-x-y-z, 4), gyroscope
    #: (imu frame, rad/s, 3), accelerometer specific force (imu frame, m/s^2, 3).
    sensor_imu_quat: slice
    sensor_imu_gyro: slice
    sensor_imu_acc: slice
    #: sensordata addresses of the foot touch sensors (contact normal force, N).
    sensor_foot_force: np.ndarray
    foot_geom_ids: np.ndarray
    foot_site_ids: np.ndarray
    imu_site_id: int
    #: Geoms of the robot that can collide (base subtree, contype != 0).
    robot_collision_geom_ids: np.ndarray
    #: -1 when the model has no payload body / ground geom (the bare robot MJCF).
    payload_body_id: int
    ground_geom_id: int


def _sensor_adr(model: mujoco.MjModel, name: str, dim: int) -> int:
    sensor = model.sensor(name)
    if sensor.dim[0] != dim:
        raise ValueError(f"sensor {name} has dim {sensor.dim[0]}, expected {dim}")
    return int(sensor.adr[0])


def _sensor_slice(model: mujoco.MjModel, name: str, dim: int) -> slice:
    adr = _sensor_adr(model, name, dim)
    return slice(adr, adr + dim)


def _optional_id(model: mujoco.MjModel, objtype: mujoco.mjtObj, name: str) -> int:
    return int(mujoco.mj_name2id(model, objtype, name))


def build_indices(model: mujoco.MjModel) -> Go2Indices:
    """Look up every Go2 element of ``model`` by name.

    Raises:
        KeyError: when a joint, actuator, sensor, geom or site of the Go2 MJCF is missing.
    """
    base = model.body("base")
    base_joint = int(model.body_jntadr[base.id])
    if base_joint < 0 or model.jnt_type[base_joint] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError("body 'base' must carry a free joint")
    joints = [model.joint(n) for n in C.JOINT_NAMES]
    in_base_tree = np.array(
        [_is_descendant(model, model.geom_bodyid[g], base.id) for g in range(model.ngeom)], dtype=bool
    )
    return Go2Indices(
        base_body_id=int(base.id),
        base_qpos_adr=int(model.jnt_qposadr[base_joint]),
        base_qvel_adr=int(model.jnt_dofadr[base_joint]),
        joint_ids=np.array([j.id for j in joints]),
        joint_qpos_adr=np.array([model.jnt_qposadr[j.id] for j in joints]),
        joint_qvel_adr=np.array([model.jnt_dofadr[j.id] for j in joints]),
        actuator_ids=np.array([model.actuator(actuator_name(n)).id for n in C.JOINT_NAMES]),
        sensor_joint_pos=np.array([_sensor_adr(model, f"{n}_pos", 1) for n in C.JOINT_NAMES]),
        sensor_joint_vel=np.array([_sensor_adr(model, f"{n}_vel", 1) for n in C.JOINT_NAMES]),
        sensor_joint_torque=np.array([_sensor_adr(model, f"{n}_torque", 1) for n in C.JOINT_NAMES]),
        sensor_imu_quat=_sensor_slice(model, "imu_quat", 4),
        sensor_imu_gyro=_sensor_slice(model, "imu_gyro", 3),
        sensor_imu_acc=_sensor_slice(model, "imu_acc", 3),
        sensor_foot_force=np.array([_sensor_adr(model, f"{f}_touch", 1) for f in C.FOOT_NAMES]),
        foot_geom_ids=np.array([model.geom(f).id for f in C.FOOT_NAMES]),
        foot_site_ids=np.array([model.site(f).id for f in C.FOOT_NAMES]),
        imu_site_id=int(model.site("imu").id),
        robot_collision_geom_ids=np.flatnonzero(in_base_tree & (model.geom_contype != 0)),
        payload_body_id=_optional_id(model, mujoco.mjtObj.mjOBJ_BODY, scene.PAYLOAD_BODY_NAME),
        ground_geom_id=_optional_id(model, mujoco.mjtObj.mjOBJ_GEOM, scene.GROUND_GEOM_NAME),
    )


def _is_descendant(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(model.body_parentid[body])
    return body == ancestor
