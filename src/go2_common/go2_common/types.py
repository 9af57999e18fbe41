"""Plain records that cross node boundaries, free of ROS types.

The nodes convert ``go2_msgs`` messages to and from these records in one place
(``go2_common.conversions``); the algorithm cores only see records.

Conventions: joint arrays ``(12,)`` in Unitree motor order (FR, FL, RR, RL x
hip, thigh, calf), leg arrays ``(4,)`` / ``(4, 3)`` in leg order, quaternions
**w, x, y, z** (rotation world <- base), SI units, world frame ``odom`` and
body frame ``base`` (REP-103/105), ``tick`` = 2 ms control tick, ``stamp`` = sim
time in seconds.

Input records are not validated on construction (a record built from a message
may hold malformed arrays); each consumer validates what it reads.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from go2_common import constants as C

#: ``go2_msgs/MotorCmd`` modes: OFF outputs no torque (joint free); SERVO applies the PD law.
#: (Damping, as on the robot, is SERVO with kp = 0, kd > 0, tau = 0.)
MOTOR_MODE_OFF = 0
MOTOR_MODE_SERVO = 1

#: ``go2_msgs/MpcOutput`` status values.
MPC_STATUS_SOLVED = 0
MPC_STATUS_SOLVED_INACCURATE = 1
MPC_STATUS_FALLBACK_PREVIOUS = 2
MPC_STATUS_FALLBACK_STATIC = 3
MPC_STATUS_NOT_READY = 4


def _zeros12() -> np.ndarray:
    return np.zeros(C.NUM_JOINTS)


@dataclasses.dataclass
class LowStateData:
    """One ``/lowstate`` sample (``go2_msgs/LowState``)."""

    tick: int
    stamp: float  #: sim time of the measurement, s
    q: Any  #: (12,) joint positions, rad
    dq: Any  #: (12,) joint velocities, rad/s
    quaternion: Any  #: (4,) IMU orientation w, x, y, z (world <- base)
    gyroscope: Any  #: (3,) angular velocity, body frame, rad/s
    accelerometer: Any  #: (3,) specific force, body frame, m/s^2 (+9.81 z at rest)
    foot_force: Any = None  #: (4,) foot contact normal force, N
    tau_est: Any = None  #: (12,) estimated (applied) joint torque, N m
    ddq: Any = None  #: (12,) joint accelerations, rad/s^2
    rpy: Any = None  #: (3,) roll, pitch, yaw of the IMU quaternion, rad
    motor_mode: Any = None  #: (12,) ``MOTOR_MODE_*`` the motors are in


@dataclasses.dataclass
class MotorCommand:
    """Targets and gains of the 12 motors (``go2_msgs/LowCmd``), motor order.

    The motor driver applies ``tau + kp (q - q_meas) + kd (dq - dq_meas)``,
    clamped to the torque limit, every physics step.
    """

    q: Any = dataclasses.field(default_factory=_zeros12)  #: (12,) target position, rad
    dq: Any = dataclasses.field(default_factory=_zeros12)  #: (12,) target velocity, rad/s
    kp: Any = dataclasses.field(default_factory=_zeros12)  #: (12,) N m/rad
    kd: Any = dataclasses.field(default_factory=_zeros12)  #: (12,) N m s/rad
    tau: Any = dataclasses.field(default_factory=_zeros12)  #: (12,) feed-forward torque, N m
    mode: Any = dataclasses.field(
        default_factory=lambda: np.full(C.NUM_JOINTS, MOTOR_MODE_SERVO))  #: (12,) MOTOR_MODE_*
    tick: int = 0  #: LowState tick this command answers (lockstep matching)
    stamp: float = 0.0  #: s

    @classmethod
    def damping(cls, kd: float, tick: int = 0, stamp: float = 0.0) -> "MotorCommand":
        """Damping as on the robot: kp = 0, kd = ``kd``, tau = 0."""
        return cls(kd=np.full(C.NUM_JOINTS, float(kd)), tick=tick, stamp=stamp)

    @classmethod
    def hold(cls, q, kp: float, kd: float, tau=None, tick: int = 0, stamp: float = 0.0) -> "MotorCommand":
        """PD about positions ``q`` (12,) with scalar gains and optional feed-forward ``tau``."""
        return cls(q=np.array(q, dtype=float), kp=np.full(C.NUM_JOINTS, float(kp)),
                   kd=np.full(C.NUM_JOINTS, float(kd)),
                   tau=_zeros12() if tau is None else np.array(tau, dtype=float),
                   tick=tick, stamp=stamp)

    def as_arrays(self) -> "MotorCommand":
        """Copy with every field a fresh float array (mode int); assumes a well-formed command."""
        return MotorCommand(q=np.array(self.q, dtype=float), dq=np.array(self.dq, dtype=float),
                            kp=np.array(self.kp, dtype=float), kd=np.array(self.kd, dtype=float),
                            tau=np.array(self.tau, dtype=float), mode=np.array(self.mode, dtype=int),
                            tick=self.tick, stamp=self.stamp)


@dataclasses.dataclass
class MpcOutputData:
    """One ``/ccmpc/output`` (``go2_msgs/MpcOutput``)."""

    tick: int  #: tick of the LowState / estimate the MPC solved for
    stamp: float  #: s
    tau_ff: Any  #: (12,) feed-forward joint torques -J^T f, N m
    q_ref: Any  #: (12,) reference joint positions, rad
    dq_ref: Any = None  #: (12,) reference joint velocities, rad/s
    grf: Any = None  #: (4, 3) ground reaction forces (ground -> foot), world frame, N
    contact: Any = None  #: (4,) reference contact, 1 stance / 0 swing
    phase_time_left: Any = None  #: (4,) time left in each leg's current stance/swing phase, s
    foot_position_ref: Any = None  #: (4, 3) reference foot positions, world, m
    base_position_ref: Any = None  #: (3,) reference base position, world, m
    base_rpy_ref: Any = None  #: (3,) reference base roll, pitch, yaw, rad
    base_linear_velocity_ref: Any = None  #: (3,) world frame, m/s
    base_angular_velocity_ref: Any = None  #: (3,) world frame, rad/s
    #: (3,) the command this output tracks: vx, vy m/s, wz rad/s, body frame (after the
    #: ramp and the heading hold); None: zeros
    command: Any = None
    solve_time_ms: float = 0.0
    iterations: int = 0
    status: int = MPC_STATUS_SOLVED  #: ``MPC_STATUS_*``; NOT_READY outputs are not to be used
    command_clamped: bool = False


@dataclasses.dataclass
class PolicyActionData:
    """One ``/policy/action`` (``go2_msgs/PolicyAction``)."""

    tick: int  #: LowState tick of the observation
    stamp: float  #: s
    action: Any  #: (12,) target joint positions a, rad
    inference_time_ms: float = 0.0


@dataclasses.dataclass
class EstimatedStateData:
    """One ``/state_estimate`` (``go2_msgs/EstimatedState``)."""

    tick: int  #: LowState tick used
    stamp: float  #: sim time of that LowState, s
    position: np.ndarray  #: (3,) base position, world, m
    quaternion: np.ndarray  #: (4,) base orientation w, x, y, z
    rpy: np.ndarray  #: (3,) roll, pitch, yaw (ZYX Euler), rad
    linear_velocity_world: np.ndarray  #: (3,) m/s
    linear_velocity_body: np.ndarray  #: (3,) m/s
    angular_velocity_body: np.ndarray  #: (3,) rad/s
    angular_velocity_world: np.ndarray  #: (3,) rad/s
    foot_positions_world: np.ndarray  #: (4, 3) foot centres, world, m
    contact_probability: np.ndarray  #: (4,) 0..1
    covariance_diagonal: np.ndarray  #: (18,) KF covariance diagonal (p 3, v 3, feet 12)
    joint_positions: np.ndarray  #: (12,) measured motor q of the LowState used, rad, motor order
    #: Sim time the LLC entered LOCOMOTION, s (its state as of the previous tick); NaN while
    #: not in LOCOMOTION.  Keyword-only, so that subclasses may add required fields.
    locomotion_since: float = dataclasses.field(default=math.nan, kw_only=True)


@dataclasses.dataclass
class GroundTruthData:
    """Simulator ground truth of the base (``/sim/ground_truth``, evaluation only)."""

    tick: int
    stamp: float  #: s
    position: np.ndarray  #: (3,) base position, world, m
    quaternion: np.ndarray  #: (4,) w, x, y, z
    linear_velocity_world: np.ndarray  #: (3,) m/s
    angular_velocity_body: np.ndarray  #: (3,) rad/s
