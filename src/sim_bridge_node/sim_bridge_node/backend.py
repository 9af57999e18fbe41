"""The bridge's simulated Go2 whatever the physics engine: the back-end interface and its shared part.

``SimBackend`` is what the bridge node, the offline loop and the tools use; an engine
(``simulator.Go2Simulator``: MuJoCo, the default; ``pybullet_sim.PyBulletGo2Simulator``)
subclasses it and implements the engine hooks (the abstract methods below).  What does
not depend on the engine lives here, once: the held motor command and its validation,
the Go2 motor law per physics step (``motor_command.motor_torque``), damping mode and the
command timeout, the tick clock, the spawn pose, the push schedule, divergence recovery
and the sensor noise.

One control tick = ``constants.CONTROL_DT`` (0.002 s) = ``CONTROL_DT / physics_dt``
physics steps.  Every physics step the motor law of the command in force is recomputed
from the current joint state, clamped to the torque limits, and applied as joint torque.

Frames and units (SI): world z up; base frame x forward, y left, z up; quaternions
**w-x-y-z**; per-joint arrays (12,) in motor order FR, FL, RR, RL x (hip, thigh, calf);
per-foot arrays (4,) in the same leg order.

Sensor timing (every engine): after a tick, q, dq, IMU orientation and gyroscope
describe the current state; ddq, tau_est, the accelerometer and the foot forces describe
the last physics step (the torque/forces that produced the current state).

Determinism: no randomness other than sensor noise, drawn from generators keyed by
(seed, tick): the same seed and command sequence give the same readings.
"""

from __future__ import annotations

import abc
import dataclasses
import math
from dataclasses import dataclass, field
from typing import ClassVar, Literal, NamedTuple

import mujoco
import numpy as np

from go2_common import constants as C
from go2_common import scene as scene_mod
from go2_common.rotations import quaternion_to_rpy
from go2_common.scene import SceneConfig
from go2_common.types import LowStateData, MotorCommand
from sim_bridge_node.engines import ENGINES
from sim_bridge_node import motor_kernel
from sim_bridge_node.motor_command import motor_torque, validate_motor_command

InitialPose = Literal["standing", "lying", "dropped"]

#: Gap left between the lowest robot geometry and the ground when spawning lying, m.
SPAWN_CLEARANCE_M = 0.001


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
    """Simulator settings of every engine; ``scene.physics_dt`` (0.002 or 0.001 s) is the physics step."""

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


class RawReadings(NamedTuple):
    """One engine's noise-free sensor readings of the current tick (copies; see the module
    docstring for which describe the current state and which the last physics step)."""

    q: np.ndarray  #: (12,) joint positions, rad
    dq: np.ndarray  #: (12,) joint velocities, rad/s
    ddq: np.ndarray  #: (12,) joint accelerations over the last physics step, rad/s^2
    tau: np.ndarray  #: (12,) motor torques applied over the last physics step, N m
    quaternion: np.ndarray  #: (4,) IMU orientation world <- imu, w-x-y-z
    gyroscope: np.ndarray  #: (3,) angular velocity in the IMU (= base) frame, rad/s
    accelerometer: np.ndarray  #: (3,) specific force in the IMU frame, m/s^2 (+g up at rest)
    foot_force: np.ndarray  #: (4,) normal contact force at each foot, N


def heading_yaw(quat_wxyz) -> float:
    """Yaw (rad) of the heading of a base orientation w-x-y-z (rotation about world z)."""
    w, x, y, z = quat_wxyz
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class SimBackend(abc.ABC):
    """A Go2 with the Go2 motor interface, sensors and disturbances, in some physics engine.

    Typical loop: ``reset()``, then per tick ``set_motor_command(cmd)``, ``step_tick()``,
    ``read_state()``.  After ``reset`` the motors are in damping mode until a valid
    command arrives.  The interface: ``reset``, ``set_motor_command``, ``enter_damping``,
    ``command``, ``step_tick``, ``read_state``, ``ground_truth``, ``ground_penetration_m``,
    ``time_s``, ``total_mass``, ``apply_push`` / ``clear_push`` / ``push_active``,
    ``set_payload`` / ``remove_payload``, ``set_friction``, ``close``; the counters ``tick``,
    ``physics_steps``, ``rejected_commands`` / ``last_rejection``, ``command_timeouts``,
    ``divergences``, and ``damping_active``.

    A subclass builds its world in ``__init__`` (after ``super().__init__``), then calls
    ``reset(config.seed)``.
    """

    #: The engine's name (one of ``ENGINES``).
    engine: ClassVar[str]

    def __init__(self, config: SimulatorConfig) -> None:
        self.config = config
        self._substeps = self.config.substeps
        self._motor_strength = float(self.config.motor_strength)
        self._state_cache: LowStateData | None = None
        motor_kernel.warm_up()  # compiled before the first tick, not in it

    # ------------------------------------------------------------ engine hooks
    @abc.abstractmethod
    def _restore_scene(self) -> None:
        """At reset: give the payload and the ground friction their configured values."""

    @abc.abstractmethod
    def _depth_below_level_base(self, joints: np.ndarray) -> float:
        """How far (m) the robot's lowest collision surface lies below its base origin, with
        the base level and the legs at ``joints`` (12,)."""

    @abc.abstractmethod
    def _place_robot(self) -> None:
        """Put the robot at rest in ``self._spawn_pose()``; the world's clock at ``self.tick``."""

    @abc.abstractmethod
    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Joint positions (12,) rad and velocities (12,) rad/s now (views allowed: read only)."""

    @abc.abstractmethod
    def _set_base_wrench(self, wrench_world: np.ndarray) -> None:
        """Apply ``wrench_world`` (6,: force N, torque N m, world frame) at the base's centre of
        mass over the coming physics steps, until it is set again."""

    @abc.abstractmethod
    def _base_quaternion(self) -> np.ndarray:
        """Orientation world <- base now, w-x-y-z (4,)."""

    @abc.abstractmethod
    def _physics_step(self, tau: np.ndarray) -> None:
        """One physics step with joint torques ``tau`` (12,) N m and the base wrench set."""

    @abc.abstractmethod
    def _diverged(self) -> bool:
        """Whether the last physics step left a non-finite or absurd state."""

    @abc.abstractmethod
    def _sync_clock(self) -> None:
        """After a tick: the engine's clock (if it keeps one) at ``self.tick * CONTROL_DT``."""

    @abc.abstractmethod
    def _raw_readings(self) -> RawReadings:
        """The noise-free sensor readings of the current tick."""

    @abc.abstractmethod
    def ground_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(base position world (3,) m, quat world <- base w-x-y-z (4,),
        linear velocity world (3,) m/s, angular velocity base frame (3,) rad/s), all copies."""

    @abc.abstractmethod
    def ground_penetration_m(self) -> float:
        """Deepest penetration of the robot into the ground now, m (0 if none)."""

    @property
    @abc.abstractmethod
    def total_mass(self) -> float:
        """Robot plus payload mass, kg."""

    @property
    @abc.abstractmethod
    def payload_offset_base(self) -> np.ndarray:
        """Position of the payload's centre of mass in the base frame now, m (3,)."""

    @abc.abstractmethod
    def set_payload(self, mass_kg: float, offset_base=(0.0, 0.0, 0.0)) -> None:
        """Weld a payload of ``mass_kg`` kg with its CoM at ``offset_base`` (base frame, m)."""

    @abc.abstractmethod
    def set_friction(self, mu: float) -> None:
        """Set the ground's sliding friction coefficient (from the next physics step)."""

    def close(self) -> None:  # noqa: B027 - optional: engines without resources need nothing
        """Free the engine's resources (a connection, a process); the simulator is unusable after."""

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
        self._restore_scene()
        self.tick = 0
        self.physics_steps = 0
        self.rejected_commands = 0
        self.last_rejection = ""
        self.divergences = 0
        self.command_timeouts = 0
        bias_rng = np.random.default_rng((self.seed, 0))
        self._gyro_bias = bias_rng.normal(0.0, self.config.noise.gyro_bias_std, 3)
        self._acc_bias = bias_rng.normal(0.0, self.config.noise.acc_bias_std, 3)
        self._restart_episode()
        self.enter_damping()

    def _restart_episode(self) -> None:
        """The robot back in the episode's initial pose at rest, no push."""
        self._clear_push_state()
        self._place_robot()
        self._state_cache = None

    def _spawn_pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The episode's initial (base position world (3,), quat w-x-y-z (4,), joints (12,)).

        ``standing``: the default pose on the ground; ``lying``: the lying pose
        ``SPAWN_CLEARANCE_M`` above it; ``dropped``: the default pose with the base origin
        at the drop height.  Aligned with the terrain at the spawn point, then turned by
        ``config.initial_yaw_rad`` about world z.
        """
        initial, drop_height = self._initial
        joints = C.LYING_JOINT_POSITIONS if initial == "lying" else C.DEFAULT_JOINT_POSITIONS
        if initial == "standing":
            height = scene_mod.standing_base_height()
        else:  # lying or dropped
            depth = self._depth_below_level_base(joints)
            height = depth + SPAWN_CLEARANCE_M if initial == "lying" else drop_height
            if height < depth:
                raise ValueError(f"drop_height {drop_height} m puts the robot in the ground (need >= {depth:.3f})")
        pos, quat = scene_mod.spawn_pose(self.config.scene.terrain, height)
        if self.config.initial_yaw_rad:
            half = 0.5 * self.config.initial_yaw_rad
            turned = np.zeros(4)
            mujoco.mju_mulQuat(turned, np.array([math.cos(half), 0.0, 0.0, math.sin(half)]), quat)
            quat = turned
        return pos, quat, joints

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
        for _ in range(self._substeps):
            q, dq = self._joint_state()
            tau = motor_torque(self._command, q, dq)
            self._update_push()
            self._physics_step(tau if self._motor_strength == 1.0 else self._motor_strength * tau)
            self.physics_steps += 1
            if self._diverged():
                self._recover_from_divergence()
                break
        self.tick += 1
        self._sync_clock()  # the integer tick count is the clock (no drift)
        self._state_cache = None

    def _recover_from_divergence(self) -> None:
        """Restart from the episode's initial pose in damping mode instead of crashing."""
        self.divergences += 1
        self._restart_episode()
        self.enter_damping()

    @property
    def time_s(self) -> float:
        return self.tick * C.CONTROL_DT

    # ----------------------------------------------------------------- sensing
    def read_state(self) -> LowStateData:
        """The LowState of the current tick (with noise if configured); same object per tick."""
        if self._state_cache is None:
            self._state_cache = self._measure()
        return self._state_cache

    def _measure(self) -> LowStateData:
        q, dq, ddq, tau, quat, gyro, acc, foot = self._raw_readings()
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
        return LowStateData(tick=self.tick, stamp=self.tick * C.CONTROL_DT, q=q, dq=dq, ddq=ddq, tau_est=tau,
                            quaternion=quat, gyroscope=gyro, accelerometer=acc, rpy=quaternion_to_rpy(quat),
                            foot_force=foot)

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
        self._set_base_wrench(np.zeros(6))

    def _update_push(self) -> None:
        """Before a physics step: apply the push for this step, or end it."""
        steps_left = self._push_steps_left
        if steps_left is None or steps_left > 0:
            wrench = self._push_wrench
            if self._push_frame == "body":
                yaw = heading_yaw(self._base_quaternion())
                c, s = math.cos(yaw), math.sin(yaw)
                rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
                wrench = np.concatenate([rot @ wrench[:3], rot @ wrench[3:]])
            self._set_base_wrench(wrench)
            if steps_left is not None:
                self._push_steps_left = steps_left - 1
        elif self._push_wrench.any():
            self._clear_push_state()

    @property
    def push_active(self) -> bool:
        return self._push_steps_left is None or self._push_steps_left > 0

    def remove_payload(self) -> None:
        """Remove the payload (mass 0)."""
        self.set_payload(0.0, self.payload_offset_base)


def scenario_events(sim: SimBackend, scenario) -> dict[int, list]:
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


def create_simulator(engine: str, config: SimulatorConfig) -> SimBackend:
    """A simulator of ``engine`` (one of ``ENGINES``) with ``config``, reset to ``config.seed``.

    The engine's module is imported only here, so a MuJoCo bridge never imports pybullet.
    """
    if engine == "mujoco":
        from sim_bridge_node.simulator import Go2Simulator  # noqa: PLC0415
        return Go2Simulator(config)
    if engine == "pybullet":
        from sim_bridge_node.pybullet_sim import PyBulletGo2Simulator  # noqa: PLC0415
        return PyBulletGo2Simulator(config)
    raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
