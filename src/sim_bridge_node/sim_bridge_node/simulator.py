"""ROS-free simulator core of the bridge: a MuJoCo Go2 behind the Go2 low-level motor interface.

One control tick = ``constants.CONTROL_DT`` (0.002 s) = ``CONTROL_DT / physics_dt``
physics steps.  Every physics step the motor driver law of the last valid
``MotorCommand`` is recomputed from the current joint state (as the Go2's motor
drivers do), clamped to the torque limits, and applied through torque actuators.

Frames and units (SI): world z up; base frame x forward, y left, z up; quaternions
**w-x-y-z**; per-joint arrays (12,) in motor order FR, FL, RR, RL x (hip, thigh,
calf); per-foot arrays (4,) in the same leg order.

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

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from go2_common import constants as C
from go2_common import scene as scene_mod
from go2_common.mujoco_indexing import build_indices
from go2_common.scene import SceneConfig

from go2_common.rotations import quaternion_to_rpy
from go2_common.types import LowStateData, MotorCommand
from sim_bridge_node.motor_command import motor_torque, validate_motor_command

__all__ = [
    "Go2Simulator",
    "LowStateData",
    "MotorCommand",
    "NoiseConfig",
    "SimulatorConfig",
    "validate_motor_command",
]

InitialPose = Literal["standing", "lying", "dropped"]

_DIVERGENCE_WARNINGS = np.array([
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
])
#: Gap left between the lowest robot geom and the ground when spawning lying, m.
_SPAWN_CLEARANCE_M = 0.001


@dataclass
class NoiseConfig:
    """Gaussian sensor noise (std per reading) and per-episode bias (std of its draw).

    All zero by default (noise-free readings).
    """

    joint_pos_std: float = 0.0  # rad
    joint_vel_std: float = 0.0  # rad/s
    joint_torque_std: float = 0.0  # N m
    gyro_std: float = 0.0  # rad/s
    gyro_bias_std: float = 0.0  # rad/s, drawn once per reset
    acc_std: float = 0.0  # m/s^2
    acc_bias_std: float = 0.0  # m/s^2, drawn once per reset
    orientation_std: float = 0.0  # rad, small random rotation of the IMU quaternion
    foot_force_std: float = 0.0  # N (readings clipped at 0)

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if not getattr(self, f.name) >= 0:
                raise ValueError(f"noise {f.name} must be >= 0")

    @property
    def enabled(self) -> bool:
        return any(getattr(self, f.name) > 0 for f in dataclasses.fields(self))


@dataclass
class SimulatorConfig:
    """Simulator settings; ``scene.physics_dt`` (0.002 or 0.001 s) is the physics step."""

    scene: SceneConfig = field(default_factory=SceneConfig)
    #: kd of damping mode (kp = 0, tau = 0), N m s/rad.
    damping_kd: float = 5.0
    #: Position targets may exceed the joint range by this much before a command is
    #: rejected, rad.
    q_limit_margin_rad: float = 0.1
    #: Without a valid command for this long the motors go to damping (None: never).
    command_timeout_s: float | None = None
    #: A |qvel| entry above this (m/s or rad/s) counts as a diverged simulation.
    divergence_qvel_limit: float = 1.0e3
    #: Yaw of the base at reset, rad (about the world z axis, after the terrain's tilt).
    initial_yaw_rad: float = 0.0
    #: Factor on the torque every motor produces (motor-strength randomisation; 1: nominal).
    motor_strength: float = 1.0
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    #: Default seed of reset() (sensor noise and biases).
    seed: int = 0

    def __post_init__(self) -> None:
        ratio = C.CONTROL_DT / self.scene.physics_dt
        if abs(ratio - round(ratio)) > 1e-9:
            raise ValueError(f"physics_dt {self.scene.physics_dt} must divide the control tick {C.CONTROL_DT}")
        if not 0 <= self.damping_kd <= C.MAX_MOTOR_KD:
            raise ValueError(f"damping_kd must be in [0, {C.MAX_MOTOR_KD}]")
        if self.command_timeout_s is not None and not self.command_timeout_s > 0:
            raise ValueError("command_timeout_s must be > 0 or None")
        if not (math.isfinite(self.initial_yaw_rad) and math.isfinite(self.motor_strength)
                and self.motor_strength > 0):
            raise ValueError("initial_yaw_rad must be finite and motor_strength finite and > 0")

    @property
    def physics_dt(self) -> float:
        return self.scene.physics_dt

    @property
    def substeps(self) -> int:
        """Physics steps per control tick."""
        return int(round(C.CONTROL_DT / self.scene.physics_dt))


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


class Go2Simulator:
    """MuJoCo Go2 with the Go2 motor interface, sensors and disturbances.

    Typical loop: ``reset()``, then per tick ``set_motor_command(cmd)``,
    ``step_tick()``, ``read_state()``.  After ``reset`` the motors are in damping mode
    until a valid command arrives.  ``model`` and ``data`` are public for tools and
    tests; change them only through the methods below during a run.
    """

    def __init__(self, config: SimulatorConfig | None = None) -> None:
        self.config = config or SimulatorConfig()
        self.model = scene_mod.build_scene(self.config.scene)
        self.data = mujoco.MjData(self.model)
        self.indices = build_indices(self.model)
        self._substeps = self.config.substeps
        self._motor_strength = float(self.config.motor_strength)
        # Per-step selectors: a slice (a view, cheaper) where the addresses are contiguous.
        self._qpos_sel = _as_slice(self.indices.joint_qpos_adr)
        self._qvel_sel = _as_slice(self.indices.joint_qvel_adr)
        self._ctrl_sel = _as_slice(self.indices.actuator_ids)
        self._warning_numbers = self.data.warning.number  # view into MjData
        self.reset(self.config.seed)

    # ------------------------------------------------------------------ reset
    def reset(self, seed: int | None = None, initial: InitialPose = "standing", drop_height: float = 0.4) -> None:
        """Start an episode.

        Args:
            seed: seed of the sensor noise and biases (default ``config.seed``).
            initial: ``standing`` (default pose, feet on the ground, base level or
                aligned with a slope), ``lying`` (lying pose, belly just above the
                ground), or ``dropped`` (default pose, base origin ``drop_height`` m
                above the ground, feet in the air).
            drop_height: base height for ``dropped``, m.

        Restores the configured payload and friction, clears pushes, zeroes the tick
        counter and the rejection/divergence counters, and enters damping mode.
        """
        if initial not in ("standing", "lying", "dropped"):
            raise ValueError(f"initial must be standing, lying or dropped, got {initial!r}")
        self.seed = self.config.seed if seed is None else int(seed)
        self._initial = (initial, float(drop_height))
        scene_cfg = self.config.scene
        scene_mod.set_payload(self.model, scene_cfg.payload_mass_kg, scene_cfg.payload_offset_base)
        scene_mod.set_ground_friction(self.model, scene_cfg.terrain.friction)
        self.tick = 0
        self.physics_steps = 0
        self.rejected_commands = 0
        self.last_rejection = ""
        self.divergences = 0
        self.command_timeouts = 0
        bias_rng = np.random.default_rng((self.seed, 0))
        self._gyro_bias = bias_rng.normal(0.0, self.config.noise.gyro_bias_std, 3)
        self._acc_bias = bias_rng.normal(0.0, self.config.noise.acc_bias_std, 3)
        self._place_robot()
        self.enter_damping()

    def _place_robot(self) -> None:
        """Put the robot in ``self._initial``'s pose at rest and recompute everything."""
        initial, drop_height = self._initial
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        joints = C.LYING_JOINT_POSITIONS if initial == "lying" else C.DEFAULT_JOINT_POSITIONS
        if initial == "standing":
            height = scene_mod.standing_base_height()
        else:  # lying or dropped
            # Lowest point of the robot below a level base origin at this joint pose.
            self._set_base_and_joints(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0, 0, 0]), joints)
            mujoco.mj_kinematics(m, d)
            depth = 1.0 - _lowest_point_z(m, d, self.indices.robot_collision_geom_ids)
            height = depth + _SPAWN_CLEARANCE_M if initial == "lying" else drop_height
            if height < depth:
                raise ValueError(f"drop_height {drop_height} m puts the robot in the ground (need >= {depth:.3f})")
        pos, quat = scene_mod.spawn_pose(self.config.scene.terrain, height)
        if self.config.initial_yaw_rad:
            half = 0.5 * self.config.initial_yaw_rad
            turned = np.zeros(4)
            mujoco.mju_mulQuat(turned, np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), quat)
            quat = turned
        mujoco.mj_resetData(m, d)
        self._set_base_and_joints(pos, quat, joints)
        d.time = self.tick * C.CONTROL_DT
        self._clear_push_state()
        mujoco.mj_forward(m, d)
        # Divergence is detected as any of these warning counters becoming non-zero.
        self._warning_numbers[_DIVERGENCE_WARNINGS] = 0
        self._state_cache: LowStateData | None = None

    def _set_base_and_joints(self, pos: np.ndarray, quat: np.ndarray, joints: np.ndarray) -> None:
        a = self.indices.base_qpos_adr
        self.data.qpos[a : a + 3] = pos
        self.data.qpos[a + 3 : a + 7] = quat
        self.data.qpos[self.indices.joint_qpos_adr] = joints

    # ---------------------------------------------------------------- commands
    def set_motor_command(self, cmd: MotorCommand) -> tuple[bool, str]:
        """Validate ``cmd`` and make it the held command; an invalid one is counted and dropped.

        Returns ``validate_motor_command``'s (ok, reason); on rejection the previous
        command stays in force.
        """
        ok, reason = validate_motor_command(cmd, self.config.q_limit_margin_rad)
        if not ok:
            self.rejected_commands += 1
            self.last_rejection = reason
            return ok, reason
        self._command = cmd.as_arrays()
        self.damping_active = False
        self._ticks_since_command = 0
        return ok, reason

    def enter_damping(self) -> None:
        """Damping mode: kp = 0, kd = ``config.damping_kd``, tau = 0 on every motor."""
        self._command = MotorCommand.damping(self.config.damping_kd).as_arrays()
        self.damping_active = True
        self._ticks_since_command = 0

    @property
    def command(self) -> MotorCommand:
        """Copy of the command in force."""
        return self._command.as_arrays()

    # -------------------------------------------------------------------- step
    def step_tick(self) -> None:
        """Advance one control tick (CONTROL_DT) = ``config.substeps`` physics steps."""
        timeout = self.config.command_timeout_s
        if timeout is not None and not self.damping_active:
            self._ticks_since_command += 1
            if self._ticks_since_command * C.CONTROL_DT > timeout + 1e-12:
                self.command_timeouts += 1
                self.enter_damping()
        m, d = self.model, self.data
        for _ in range(self._substeps):
            tau = motor_torque(self._command, d.qpos[self._qpos_sel], d.qvel[self._qvel_sel])
            d.ctrl[self._ctrl_sel] = tau if self._motor_strength == 1.0 else self._motor_strength * tau
            self._update_push()
            mujoco.mj_step2(m, d)
            mujoco.mj_step1(m, d)
            self.physics_steps += 1
            if self._diverged():
                self._recover_from_divergence()
                break
        self.tick += 1
        d.time = self.tick * C.CONTROL_DT  # integer tick count is the clock (no drift)
        self._state_cache = None

    def _diverged(self) -> bool:
        d = self.data
        if self._warning_numbers[_DIVERGENCE_WARNINGS].any():
            return True  # MuJoCo saw NaN/inf/huge qpos, qvel or qacc (and reset d)
        # max/min propagate NaN, and NaN > limit is False: test "not <=" instead.
        return not (
            -self.config.divergence_qvel_limit <= d.qvel.min() and d.qvel.max() <= self.config.divergence_qvel_limit
            and np.isfinite(d.qpos.sum())
        )

    def _recover_from_divergence(self) -> None:
        """Restart from the episode's initial pose in damping mode instead of crashing."""
        self.divergences += 1
        self._place_robot()
        self.enter_damping()

    # ----------------------------------------------------------------- sensing
    def read_state(self) -> LowStateData:
        """The LowState of the current tick (with noise if configured); same object per tick."""
        if self._state_cache is None:
            self._state_cache = self._measure()
        return self._state_cache

    def _measure(self) -> LowStateData:
        ix, sd = self.indices, self.data.sensordata
        q = sd[ix.sensor_joint_pos].copy()
        dq = sd[ix.sensor_joint_vel].copy()
        tau = sd[ix.sensor_joint_torque].copy()
        quat = sd[ix.sensor_imu_quat].copy()
        gyro = sd[ix.sensor_imu_gyro].copy()
        acc = sd[ix.sensor_imu_acc].copy()
        foot = sd[ix.sensor_foot_force].copy()
        noise = self.config.noise
        if noise.enabled:
            # Keyed by (seed, tick): readings do not depend on how often one reads.
            rng = np.random.default_rng((self.seed, 1, self.tick))
            q += rng.normal(0.0, noise.joint_pos_std, 12)
            dq += rng.normal(0.0, noise.joint_vel_std, 12)
            tau += rng.normal(0.0, noise.joint_torque_std, 12)
            gyro += self._gyro_bias + rng.normal(0.0, noise.gyro_std, 3)
            acc += self._acc_bias + rng.normal(0.0, noise.acc_std, 3)
            mujoco.mju_quatIntegrate(quat, rng.normal(0.0, noise.orientation_std, 3), 1.0)
            foot = np.maximum(foot + rng.normal(0.0, noise.foot_force_std, 4), 0.0)
        return LowStateData(
            tick=self.tick,
            stamp=self.tick * C.CONTROL_DT,
            q=q,
            dq=dq,
            ddq=self.data.qacc[ix.joint_qvel_adr].copy(),
            tau_est=tau,
            quaternion=quat,
            gyroscope=gyro,
            accelerometer=acc,
            rpy=quaternion_to_rpy(quat),
            foot_force=foot,
        )

    def ground_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(base position world (3,) m, quat world <- base w-x-y-z (4,),
        linear velocity world (3,) m/s, angular velocity base frame (3,) rad/s), all copies."""
        a, v = self.indices.base_qpos_adr, self.indices.base_qvel_adr
        qpos, qvel = self.data.qpos, self.data.qvel
        return qpos[a : a + 3].copy(), qpos[a + 3 : a + 7].copy(), qvel[v : v + 3].copy(), qvel[v + 3 : v + 6].copy()

    def ground_penetration_m(self) -> float:
        """Deepest penetration of a robot geom into the ground now, m (0 if none)."""
        d, ground = self.data, self.indices.ground_geom_id
        deepest = 0.0
        for i in range(d.ncon):
            c = d.contact[i]
            if ground in (c.geom1, c.geom2):
                deepest = max(deepest, -float(c.dist))
        return deepest

    @property
    def time_s(self) -> float:
        return self.tick * C.CONTROL_DT

    @property
    def total_mass(self) -> float:
        """Robot plus payload mass, kg."""
        return scene_mod.total_mass(self.model)

    # ------------------------------------------------------------ disturbances
    def apply_push(self, force_world, torque_world=(0.0, 0.0, 0.0), duration_s: float | None = None,
                   frame: str = "world") -> None:
        """Apply a wrench at the base's centre of mass (N (3,), N m (3,)).

        ``frame``: "world", or "body" for the robot's heading frame (x forward, y
        left, z up; yaw only, so a horizontal push stays horizontal), which turns
        with the robot: the wrench is rotated by the base yaw before every physics
        step.  Lasts ``duration_s`` (rounded to whole physics steps) or, with None,
        until ``clear_push``.  Replaces any push in progress.
        """
        wrench = np.concatenate([np.asarray(force_world, dtype=float), np.asarray(torque_world, dtype=float)])
        if wrench.shape != (6,) or not np.all(np.isfinite(wrench)):
            raise ValueError("force_world and torque_world must be 3 finite numbers each")
        if duration_s is not None and not duration_s > 0:
            raise ValueError("duration_s must be > 0 or None")
        if frame not in ("world", "body"):
            raise ValueError(f"frame must be 'world' or 'body', got {frame!r}")
        self._push_frame = frame
        self._push_wrench = wrench
        self._push_steps_left = None if duration_s is None else int(round(duration_s / self.config.physics_dt))

    def clear_push(self) -> None:
        """Stop any push now."""
        self._clear_push_state()

    def _clear_push_state(self) -> None:
        self._push_frame = "world"
        self._push_wrench = np.zeros(6)
        self._push_steps_left = 0
        self.data.xfrc_applied[self.indices.base_body_id] = 0.0

    def _update_push(self) -> None:
        """Before a physics step: apply the push for this step, or end it."""
        steps_left = self._push_steps_left
        if steps_left is None or steps_left > 0:
            wrench = self._push_wrench
            if self._push_frame == "body":
                w, x, y, z = self.data.xquat[self.indices.base_body_id]
                yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
                c, s = math.cos(yaw), math.sin(yaw)
                rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
                wrench = np.concatenate([rot @ wrench[:3], rot @ wrench[3:]])
            self.data.xfrc_applied[self.indices.base_body_id] = wrench
            if steps_left is not None:
                self._push_steps_left = steps_left - 1
        elif self._push_wrench.any():
            self._clear_push_state()

    @property
    def push_active(self) -> bool:
        return self._push_steps_left is None or self._push_steps_left > 0

    def set_payload(self, mass_kg: float, offset_base=(0.0, 0.0, 0.0)) -> None:
        """Weld a payload of ``mass_kg`` kg with its CoM at ``offset_base`` (base frame, m)."""
        scene_mod.set_payload(self.model, mass_kg, offset_base)
        mujoco.mj_forward(self.model, self.data)  # refresh mass matrix etc. for the next step
        self._state_cache = None

    def remove_payload(self) -> None:
        """Remove the payload (mass 0)."""
        self.set_payload(0.0, self.model.body_pos[self.indices.payload_body_id].copy())

    def set_friction(self, mu: float) -> None:
        """Set the ground's sliding friction coefficient (from the next physics step)."""
        scene_mod.set_ground_friction(self.model, mu)
        mujoco.mj_forward(self.model, self.data)  # contacts of the current state get mu now
        self._state_cache = None


def scenario_events(sim: "Go2Simulator", scenario) -> dict[int, list]:
    """The pushes and payloads of a ``go2_common.scenario.Scenario`` as actions on ``sim``,
    keyed by the control tick at which they start (run them before stepping that tick)."""
    events: dict[int, list] = {}
    for push in scenario.pushes:
        events.setdefault(int(round(push.start_s / C.CONTROL_DT)), []).append(
            lambda p=push: sim.apply_push(p.force, (0.0, 0.0, 0.0), p.duration_s, p.frame))
    for payload in scenario.payloads:
        events.setdefault(int(round(payload.start_s / C.CONTROL_DT)), []).append(
            lambda p=payload: sim.set_payload(p.mass_kg, p.offset_base))
    return events
