"""The MuJoCo back-end of the bridge (the default engine): a MuJoCo Go2 behind the Go2 motor interface.

The engine-independent part (command, motor law, damping, timeout, pushes, noise, the
interface itself) is ``backend.SimBackend``; this module adds MuJoCo: the scene of
``go2_common.scene`` (the project's MJCF), torque actuators, and the MJCF's sensors.
Frames, units and shapes as in ``backend``.

Sensor timing: each physics step runs ``mj_step2`` (acceleration, constraint forces,
integration) then ``mj_step1`` (kinematics, contacts, position/velocity sensors of the
new state).  So after a tick, q, dq, IMU orientation and gyroscope describe the
current state; ddq, tau_est, the accelerometer and the foot forces describe the last
physics step (the torque/forces that produced the current state).

Determinism: the simulation uses no randomness other than sensor noise, drawn from
generators keyed by (seed, tick); the same seed and command sequence give
bit-identical trajectories and readings.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from go2_common import constants as C
from go2_common import scene as scene_mod
from go2_common.mujoco_indexing import build_indices

from go2_common.types import LowStateData, MotorCommand
from sim_bridge_node.backend import (NoiseConfig, RawReadings, SimBackend, SimulatorConfig,
                                     scenario_events)
from sim_bridge_node.motor_command import validate_motor_command

__all__ = [
    "Go2Simulator",
    "LowStateData",
    "MotorCommand",
    "NoiseConfig",
    "SimulatorConfig",
    "scenario_events",
    "validate_motor_command",
]

_DIVERGENCE_WARNINGS = np.array([
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
])


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice when they are consecutive, else unchanged."""
    if len(indices) and np.array_equal(indices, np.arange(indices[0], indices[0] + len(indices))):
        return slice(int(indices[0]), int(indices[0]) + len(indices))
    return indices


def _lowest_point_z(model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray) -> float:
    """Lowest world z over the surfaces of ``geom_ids`` (after mj_kinematics), m."""
    lowest = math.inf
    for g in geom_ids:
        size = model.geom_size[g]
        axes_z = data.geom_xmat[g].reshape(3, 3)[2]  # z components of the geom axes
        z = data.geom_xpos[g, 2]
        gtype = model.geom_type[g]
        if gtype == mujoco.mjtGeom.mjGEOM_SPHERE:
            bottom = z - size[0]
        elif gtype == mujoco.mjtGeom.mjGEOM_CAPSULE:
            bottom = z - abs(axes_z[2]) * size[1] - size[0]
        elif gtype == mujoco.mjtGeom.mjGEOM_CYLINDER:
            bottom = z - abs(axes_z[2]) * size[1] - size[0] * math.sqrt(max(0.0, 1.0 - axes_z[2] ** 2))
        elif gtype == mujoco.mjtGeom.mjGEOM_BOX:
            bottom = z - float(np.abs(axes_z) @ size)
        else:
            bottom = z - model.geom_rbound[g]
        lowest = min(lowest, bottom)
    return lowest


class Go2Simulator(SimBackend):
    """MuJoCo Go2 with the Go2 motor interface, sensors and disturbances (``SimBackend``).

    ``model`` and ``data`` are public for tools and tests (the viewer, the video); change
    them only through the methods of ``SimBackend`` during a run.
    """

    engine = "mujoco"

    def __init__(self, config: SimulatorConfig | None = None) -> None:
        super().__init__(config or SimulatorConfig())
        self.model = scene_mod.build_scene(self.config.scene)
        self.data = mujoco.MjData(self.model)
        self.indices = build_indices(self.model)
        # Per-step selectors: a slice (a view, cheaper) where the addresses are contiguous.
        self._qpos_sel = _as_slice(self.indices.joint_qpos_adr)
        self._qvel_sel = _as_slice(self.indices.joint_qvel_adr)
        self._ctrl_sel = _as_slice(self.indices.actuator_ids)
        self._warning_numbers = self.data.warning.number  # view into MjData
        self.reset(self.config.seed)

    # ------------------------------------------------------------ engine hooks
    def _restore_scene(self) -> None:
        scene_cfg = self.config.scene
        scene_mod.set_payload(self.model, scene_cfg.payload_mass_kg, scene_cfg.payload_offset_base)
        scene_mod.set_ground_friction(self.model, scene_cfg.terrain.friction)

    def _depth_below_level_base(self, joints: np.ndarray) -> float:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._set_base_and_joints(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0, 0, 0]), joints)
        mujoco.mj_kinematics(m, d)
        return 1.0 - _lowest_point_z(m, d, self.indices.robot_collision_geom_ids)

    def _place_robot(self) -> None:
        m, d = self.model, self.data
        pos, quat, joints = self._spawn_pose()
        mujoco.mj_resetData(m, d)
        self._set_base_and_joints(pos, quat, joints)
        d.time = self.tick * C.CONTROL_DT
        mujoco.mj_forward(m, d)
        # Divergence is detected as any of these warning counters becoming non-zero.
        self._warning_numbers[_DIVERGENCE_WARNINGS] = 0

    def _set_base_and_joints(self, pos: np.ndarray, quat: np.ndarray, joints: np.ndarray) -> None:
        a = self.indices.base_qpos_adr
        self.data.qpos[a : a + 3] = pos
        self.data.qpos[a + 3 : a + 7] = quat
        self.data.qpos[self.indices.joint_qpos_adr] = joints

    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self.data.qpos[self._qpos_sel], self.data.qvel[self._qvel_sel]

    def _set_base_wrench(self, wrench_world: np.ndarray) -> None:
        self.data.xfrc_applied[self.indices.base_body_id] = wrench_world  # at the body's CoM

    def _base_quaternion(self) -> np.ndarray:
        return self.data.xquat[self.indices.base_body_id]

    def _physics_step(self, tau: np.ndarray) -> None:
        m, d = self.model, self.data
        d.ctrl[self._ctrl_sel] = tau
        mujoco.mj_step2(m, d)
        mujoco.mj_step1(m, d)

    def _diverged(self) -> bool:
        d = self.data
        if self._warning_numbers[_DIVERGENCE_WARNINGS].any():
            return True  # MuJoCo saw NaN/inf/huge qpos, qvel or qacc (and reset d)
        # max/min propagate NaN, and NaN > limit is False: test "not <=" instead.
        return not (
            -self.config.divergence_qvel_limit <= d.qvel.min() and d.qvel.max() <= self.config.divergence_qvel_limit
            and np.isfinite(d.qpos.sum())
        )

    def _sync_clock(self) -> None:
        self.data.time = self.tick * C.CONTROL_DT

    def _raw_readings(self) -> RawReadings:
        ix, sd = self.indices, self.data.sensordata
        return RawReadings(
            q=sd[ix.sensor_joint_pos].copy(),
            dq=sd[ix.sensor_joint_vel].copy(),
            ddq=self.data.qacc[ix.joint_qvel_adr].copy(),
            tau=sd[ix.sensor_joint_torque].copy(),
            quaternion=sd[ix.sensor_imu_quat].copy(),
            gyroscope=sd[ix.sensor_imu_gyro].copy(),
            accelerometer=sd[ix.sensor_imu_acc].copy(),
            foot_force=sd[ix.sensor_foot_force].copy(),
        )

    # ------------------------------------------------------------------ state
    def ground_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        a, v = self.indices.base_qpos_adr, self.indices.base_qvel_adr
        qpos, qvel = self.data.qpos, self.data.qvel
        return qpos[a : a + 3].copy(), qpos[a + 3 : a + 7].copy(), qvel[v : v + 3].copy(), qvel[v + 3 : v + 6].copy()

    def ground_penetration_m(self) -> float:
        d, ground = self.data, self.indices.ground_geom_id
        deepest = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if ground in (c.geom1, c.geom2):
                deepest = max(deepest, -float(c.dist))
        return deepest

    @property
    def total_mass(self) -> float:
        return scene_mod.total_mass(self.model)

    # ------------------------------------------------------------ disturbances
    @property
    def payload_offset_base(self) -> np.ndarray:
        return self.model.body_pos[self.indices.payload_body_id].copy()

    def set_payload(self, mass_kg: float, offset_base=(0.0, 0.0, 0.0)) -> None:
        scene_mod.set_payload(self.model, mass_kg, offset_base)
        mujoco.mj_forward(self.model, self.data)  # refresh mass matrix etc. for the next step
        self._state_cache = None

    def set_friction(self, mu: float) -> None:
        scene_mod.set_ground_friction(self.model, mu)
        mujoco.mj_forward(self.model, self.data)  # contacts of the current state get mu now
        self._state_cache = None
