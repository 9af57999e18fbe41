"""``CcmpcController``: one MPC tick from the estimated state to GRFs and torques.

Per call of ``step(base_state, q, command, t)``:

1. validate inputs, clamp the command to the dataset grid box;
2. gait at ``t`` (contact now / over the horizon, phase time left);
3. kinematics at the measured ``q`` (pinocchio ``Go2Model`` or, without a
   model, ``go2_common.leg_kinematics``): measured foot positions and leg
   Jacobians;
4. foot memory: a stance foot is fixed in the world where it touched down;
   a swing foot follows the swing trajectory from its lift-off point to the
   Raibert foothold (``footholds``);
5. joint references ``q_ref``/``dq_ref`` by inverse kinematics of the foot
   references relative to the measured base pose, at the current time
   (clipped to the joint position / velocity limits);
6. the convex MPC: reference trajectory from the command (height
   ``mpc.desired_height``, zero roll/pitch, yaw integrated from the current
   yaw), SRBD matrices about the reference yaw with the feet relative to the
   reference CoM, chance-constraint tightening, OSQP;
7. ``grf`` = first step's forces (swing feet exactly zero, projected onto the
   constraints), ``tau_ff = -J^T f`` at the measured ``q``.

It never raises: a failed / infeasible / non-finite solve uses the previous
solution shifted in time if it is at most ``fallback_max_age`` old, else the
static distribution ``m g / n_stance`` per stance foot (``MpcStatus``).  Invalid
inputs (non-finite or wrong shapes) give the static fallback too.

Frames: world = ``odom``; GRFs are world-frame forces of the ground on the
feet; base linear velocity world frame; angular velocity world or body (say
which in ``BaseState``).  Quaternions w-x-y-z.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from go2_common import leg_kernel
from go2_common import leg_kinematics as lk
from go2_common.constants import (
    DEFAULT_JOINT_POSITIONS,
    FOOT_RADIUS,
    JOINT_LOWER_LIMITS,
    JOINT_UPPER_LIMITS,
    JOINT_VELOCITY_LIMIT,
    NUM_JOINTS,
    NUM_LEGS,
)
from go2_common.rotations import (quaternion_to_rotation_matrix, rotation_matrix_to_quaternion,
                                  rotation_matrix_to_rpy, rpy_to_rotation_matrix)
from go2_common.types import (
    MPC_STATUS_FALLBACK_PREVIOUS,
    MPC_STATUS_FALLBACK_STATIC,
    MPC_STATUS_NOT_READY,
    MPC_STATUS_SOLVED,
    MPC_STATUS_SOLVED_INACCURATE,
)

from .chance import ChanceTightener, cross3
from .config import CcmpcConfig, ChanceConfig, ExternalForceConfig, RobotParams
from .constraints import project_forces
from .disturbance import ExternalForceObserver
from .footholds import FootholdPlanner, swing_trajectory
from .gait import GaitScheduler, GaitState
from . import joint_reference_kernel
from .qp import NX, MpcQp, QpStatus
from .srbd import HorizonModel


class MpcStatus(enum.IntEnum):
    """Status of an MPC output; values are ``go2_common.types.MPC_STATUS_*``."""

    SOLVED = MPC_STATUS_SOLVED
    SOLVED_INACCURATE = MPC_STATUS_SOLVED_INACCURATE
    FALLBACK_PREVIOUS = MPC_STATUS_FALLBACK_PREVIOUS
    FALLBACK_STATIC = MPC_STATUS_FALLBACK_STATIC
    NOT_READY = MPC_STATUS_NOT_READY

    @property
    def is_fallback(self) -> bool:
        return self in (MpcStatus.FALLBACK_PREVIOUS, MpcStatus.FALLBACK_STATIC)


@dataclass
class BaseState:
    """Estimated base state.

    Give the orientation as ``quat_wxyz`` (w, x, y, z; world <- base) or ``rpy``
    (Z-Y-X), and the angular velocity as ``ang_vel_body`` or ``ang_vel_world``.

    Attributes:
        position: (3,) base origin, world, m.
        lin_vel_world: (3,) base-origin velocity, world, m/s.
    """

    position: Any
    lin_vel_world: Any
    quat_wxyz: Any = None
    rpy: Any = None
    ang_vel_body: Any = None
    ang_vel_world: Any = None

    @classmethod
    def from_estimate(cls, est: Any) -> "BaseState":
        """From a ``go2_common.types.EstimatedStateData``."""
        return cls(
            position=est.position,
            lin_vel_world=est.linear_velocity_world,
            quat_wxyz=est.quaternion,
            ang_vel_world=est.angular_velocity_world,
        )


@dataclass
class ControllerOutput:
    """Output of one ``CcmpcController.step``.

    Arrays are fresh (owned by this record).  Leg order FR, FL, RR, RL; joints
    in motor order; world frame unless stated.

    Attributes:
        t: time of the input state, s.
        grf_world: (4, 3) ground reaction forces (ground on foot), N.
        tau_ff: (12,) ``-J^T f`` at the measured q (swing legs 0), N m.
        q_ref, dq_ref: (12,) joint references at ``t``, rad, rad/s.
        contact: (4,) bool reference contact (stance) at ``t``.
        phase_time_left: (4,) time until each leg's current stance/swing ends, s.
        swing_fraction: (4,) swing progress, 0 for stance legs.
        foot_position_ref, foot_velocity_ref: (4, 3) foot-centre references, m, m/s.
        base_position_ref: (3,) reference base origin at ``t``: measured xy,
            desired height; base_rpy_ref: (3,) (0, 0, measured yaw);
        base_lin_vel_ref: (3,) commanded velocity, world; base_ang_vel_ref: (3,) (0, 0, wz).
        command: (3,) command used (after clamping); command_clamped: bool.
        status: ``MpcStatus``; qp_status: the QP's ``QpStatus`` (None if no solve).
        solve_time_s: OSQP time of this call (update/refactorisation + solve).
        cycle_time_s: wall time of the whole ``step``.
        iterations: OSQP iterations.
        standing: True when the all-stance standing mode was used.
        grf_horizon: (N, 4, 3) planned forces; state_horizon: (N, 12) predicted
            SRBD states (rpy, p_com, omega, v) for steps 1..N (NaN on fallback).
        tightening: (N, 4, 5) chance-constraint tightening (zeros for nominal MPC).
        detail: short reason on fallback, else "".
    """

    t: float
    grf_world: np.ndarray
    tau_ff: np.ndarray
    q_ref: np.ndarray
    dq_ref: np.ndarray
    contact: np.ndarray
    phase_time_left: np.ndarray
    swing_fraction: np.ndarray
    foot_position_ref: np.ndarray
    foot_velocity_ref: np.ndarray
    base_position_ref: np.ndarray
    base_rpy_ref: np.ndarray
    base_lin_vel_ref: np.ndarray
    base_ang_vel_ref: np.ndarray
    command: np.ndarray
    command_clamped: bool
    status: MpcStatus
    qp_status: QpStatus | None
    solve_time_s: float
    cycle_time_s: float
    iterations: int
    standing: bool
    grf_horizon: np.ndarray
    state_horizon: np.ndarray
    tightening: np.ndarray
    detail: str = ""

    def to_record(self, tick: int, stamp: float | None = None):
        """As a ``go2_common.types.MpcOutputData`` (the ``/ccmpc/output`` record)."""
        from go2_common.types import MpcOutputData as Record  # noqa: PLC0415  (the message record)

        return Record(
            tick=int(tick),
            stamp=float(self.t if stamp is None else stamp),
            tau_ff=self.tau_ff.copy(),
            q_ref=self.q_ref.copy(),
            dq_ref=self.dq_ref.copy(),
            grf=self.grf_world.copy(),
            contact=self.contact.astype(float),
            phase_time_left=self.phase_time_left.copy(),
            foot_position_ref=self.foot_position_ref.copy(),
            base_position_ref=self.base_position_ref.copy(),
            base_rpy_ref=self.base_rpy_ref.copy(),
            base_linear_velocity_ref=self.base_lin_vel_ref.copy(),
            base_angular_velocity_ref=self.base_ang_vel_ref.copy(),
            solve_time_ms=1e3 * self.solve_time_s,
            iterations=int(self.iterations),
            status=int(self.status),
            command_clamped=bool(self.command_clamped),
        )


class _AnalyticKinematics:
    """Foot kinematics from ``go2_common.leg_kinematics`` (no pinocchio)."""

    def feet(self, p: np.ndarray, R: np.ndarray, quat: np.ndarray, q: np.ndarray):
        feet_b = lk.foot_positions_base(q)
        J = lk.foot_jacobians_base(q)
        feet_w = feet_b @ R.T + p
        return feet_w, J, None

    @staticmethod
    def torques(handle: Any, J: np.ndarray, R: np.ndarray, grf: np.ndarray) -> np.ndarray:
        f_base = grf @ R  # rows R^T f
        return -np.matmul(f_base[:, None, :], J).reshape(NUM_JOINTS)


class _CompiledKinematics:
    """Foot kinematics and ``-J^T f`` of the analytic legs, compiled (``go2_common.leg_kernel``):
    the numbers of ``_PinocchioKinematics`` to ~1e-15, without its per-call overhead."""

    def __init__(self) -> None:
        leg_kernel.warm_up()

    @staticmethod
    def feet(p: np.ndarray, R: np.ndarray, quat: np.ndarray, q: np.ndarray):
        feet_b, J = leg_kernel.feet_and_jacobians(q)
        return leg_kernel.feet_world(feet_b, p, R), J, None

    @staticmethod
    def torques(handle: Any, J: np.ndarray, R: np.ndarray, grf: np.ndarray) -> np.ndarray:
        return leg_kernel.torques(J, R, grf)


class _PinocchioKinematics:
    """Foot kinematics and ``-J^T f`` from a ``go2_common.kinematics.Go2Model``."""

    def __init__(self, model: Any):
        self.model = model

    def feet(self, p: np.ndarray, R: np.ndarray, quat: np.ndarray, q: np.ndarray):
        fk = self.model.foot_kinematics(p, quat, q)
        return fk.positions_world, fk.leg_jacobians_base, fk

    @staticmethod
    def torques(handle: Any, J: np.ndarray, R: np.ndarray, grf: np.ndarray) -> np.ndarray:
        return np.asarray(handle.feedforward_torques(grf), dtype=float)


@dataclass
class _FootMemory:
    anchor: np.ndarray = field(default_factory=lambda: np.zeros((NUM_LEGS, 3)))
    liftoff: np.ndarray = field(default_factory=lambda: np.zeros((NUM_LEGS, 3)))
    prev_contact: np.ndarray = field(default_factory=lambda: np.ones(NUM_LEGS, dtype=bool))
    prev_t: float = -math.inf
    valid: bool = False


class CcmpcController:
    """Chance-constrained convex MPC of the Go2 (see the module docstring).

    Args:
        config: ``CcmpcConfig``.
        robot: single-rigid-body parameters (``RobotParams.from_model(model)``).
        model: ``go2_common.kinematics.Go2Model``; with it the foot kinematics and
            ``tau_ff = -J^T f`` of each cycle come from the compiled analytic legs
            (``go2_common.leg_kernel``, the same numbers as pinocchio's to ~1e-15),
            or from pinocchio where numba is missing or ``pinocchio_kinematics``;
            None uses the analytic ``leg_kinematics`` in NumPy.
        pinocchio_kinematics: the foot kinematics from ``model`` (pinocchio) every cycle.

    Raises:
        CcmpcConfigError / RobotModelError / QpSetupError at construction.
    """

    def __init__(self, config: CcmpcConfig, robot: RobotParams, model: Any = None,
                 pinocchio_kinematics: bool = False):
        self.cfg = config
        self.robot = robot
        mpc = config.mpc
        self.N = mpc.horizon
        self.dt = mpc.dt
        self.g = mpc.gravity
        self.mass = robot.mass
        self.f_max = mpc.f_max_newton(robot.mass)
        self.com_b = np.asarray(robot.com_offset_base, dtype=float)
        if model is None:
            self._kin = _AnalyticKinematics()
        elif leg_kernel.AVAILABLE and not pinocchio_kinematics:
            self._kin = _CompiledKinematics()
        else:
            self._kin = _PinocchioKinematics(model)
        self.gait = GaitScheduler(config.gait, self.N, self.dt)
        self.planner = FootholdPlanner(config.footholds, config.gait.stance_time, mpc.desired_height, self.g)
        self.model = HorizonModel(robot.mass, robot.inertia_body, self.dt, mpc.discretization)
        self._g_column = self.model.gravity_column()
        self.qp = MpcQp(
            self.N,
            self.dt,
            np.asarray(mpc.state_weights),
            mpc.force_weight,
            mpc.friction_coefficient,
            robot.mass,
            zoh=(mpc.discretization == "zoh"),
            qp_cfg=config.qp,
            f_min=mpc.f_min,
            f_max=self.f_max,
            box_rows=False,
            weight=robot.mass * mpc.gravity if mpc.force_reference == "static" else 0.0,
        )
        # Nominal feet relative to the CoM in the yaw frame (for the CC gains).
        nominal = np.zeros((NUM_LEGS, 3))
        nominal[:, :2] = self.planner.nominal_xy
        nominal[:, 2] = FOOT_RADIUS - mpc.desired_height
        nominal -= self.com_b
        self._nominal_feet_yaw = nominal
        self._robot = robot
        self.chance = self._tightener(config.chance)
        self._k_dt = np.arange(self.N) * self.dt
        self._k1_dt = np.arange(1, self.N + 1) * self.dt
        self._lo = config.command_limits.lower()
        self._hi = config.command_limits.upper()
        self._lo_list = self._lo.tolist()
        self._hi_list = self._hi.tolist()
        self._zero_t = np.zeros((self.N, NUM_LEGS, 5))
        self._mem = _FootMemory()
        self._last_U: np.ndarray | None = None
        self._last_t = -math.inf
        self._nan_states = np.full((self.N, NX), np.nan)
        self.force_observer = (ExternalForceObserver(config.external_force, robot.mass)
                               if config.external_force.enabled else None)
        #: Sum of the ground reaction forces of the last output, world, N (the observer's input).
        self._applied_grf_sum: np.ndarray | None = None
        #: The joint references compiled (joint_reference_kernel), where numba is there.
        self._joint_kernel = (joint_reference_kernel.JointReferenceKernel() if joint_reference_kernel.AVAILABLE
                              else None)
        if self._joint_kernel is not None:
            self._joint_kernel.warm_up()

    # ---------------------------------------------------------------- helpers
    @classmethod
    def from_model(cls, config: CcmpcConfig | None = None, model: Any = None,
                   pinocchio_kinematics: bool = False) -> "CcmpcController":
        """Controller with the pinocchio model (built from the packaged MJCF if None); see the
        class docstring for ``pinocchio_kinematics``."""
        if model is None:
            from go2_common.kinematics import Go2Model

            model = Go2Model()
        return cls(config or CcmpcConfig(), RobotParams.from_model(model), model, pinocchio_kinematics)

    def warm_up(self, cycles: int = 3) -> float:
        """Run ``cycles`` steps on the nominal standing state at 500 Hz, then ``reset``;
        return the first step's time, s.

        A node calls it before it answers its first estimate: the first step computes the
        DARE gain, loads the compiled tightening and fills pinocchio's and OSQP's buffers,
        which in the first tick of a realtime run made ~1 s of MPC outputs late."""
        from go2_common.constants import CONTROL_DT  # noqa: PLC0415

        from .rollout import SrbdRollout  # noqa: PLC0415  (rollout imports this module)

        rollout = SrbdRollout(self, np.zeros(3))
        first_s = 0.0
        for index in range(max(1, int(cycles))):
            out = rollout.control()
            if index == 0:
                first_s = out.cycle_time_s
            rollout.advance(out, CONTROL_DT)
        self.reset()
        return first_s

    def reset(self) -> None:
        """Forget the foot memory and the previous solution; cold-start OSQP."""
        self._mem = _FootMemory()
        self._last_U = None
        self._last_t = -math.inf
        self._applied_grf_sum = None
        if self.force_observer is not None:
            self.force_observer.reset()
        self.qp.solver.warm_start(x=np.zeros(self.qp.n), y=np.zeros(self.qp.m))

    def clamp_command(self, command: Any) -> tuple[np.ndarray, bool]:
        """Clamp (vx, vy, wz) to the command box; non-finite entries become 0."""
        try:
            vals = [float(x) for x in command]
        except (TypeError, ValueError):
            return np.zeros(3), True
        if len(vals) != 3:
            return np.zeros(3), True
        out = []
        clamped = False
        for x, lo, hi in zip(vals, self._lo_list, self._hi_list):
            if not math.isfinite(x):
                x, clamped = 0.0, True
            y = lo if x < lo else (hi if x > hi else x)
            clamped = clamped or y != x
            out.append(y)
        return np.array(out), clamped

    def static_forces(self, contact: np.ndarray) -> np.ndarray:
        """(4, 3) ``m g / n_stance`` on each stance foot (clipped to f_max)."""
        f = np.zeros((NUM_LEGS, 3))
        n = int(np.count_nonzero(contact))
        if n:
            fz = min(self.mass * self.g / n, self.f_max)
            f[contact, 2] = max(fz, self.cfg.mpc.f_min)
        return f

    def _static_plan(self, contact_seq: np.ndarray) -> np.ndarray:
        n = contact_seq.sum(axis=1, keepdims=True)
        fz = np.where(n > 0, self.mass * self.g / np.maximum(n, 1), 0.0)
        U = np.zeros((self.N, NUM_LEGS, 3))
        U[:, :, 2] = np.where(contact_seq, np.minimum(fz, self.f_max), 0.0)
        return U

    def _tightener(self, chance: ChanceConfig) -> ChanceTightener:
        return ChanceTightener(chance, self.cfg.mpc.friction_coefficient, self._robot.mass,
                               self._robot.inertia_body, self.dt, self.N, self._nominal_feet_yaw)

    def set_chance_config(self, chance: ChanceConfig) -> None:
        """Use ``chance`` from the next step on (a live parameter change: the risk level, the
        uncertainty bounds, chance constraints on or off).  The tightener is rebuilt, with
        its gains; the QP's structure does not depend on it."""
        self.chance = self._tightener(chance)
        self.cfg.chance = chance

    def set_external_force_config(self, external_force: ExternalForceConfig) -> None:
        """Use ``external_force`` from the next step on (a live change: the estimate on or off,
        its filter and bound).  Turning it on starts the estimate from zero."""
        if not external_force.enabled:
            self.force_observer = None
        elif self.force_observer is None:
            self.force_observer = ExternalForceObserver(external_force, self.robot.mass)
        else:
            self.force_observer.cfg = external_force
        self.cfg.external_force = external_force

    # ------------------------------------------------------------------- step
    def step(self, base_state: BaseState, q: Any, command: Any, t: float) -> ControllerOutput:
        """One MPC tick (see the module docstring).  Never raises."""
        t_start = time.perf_counter()
        try:
            out = self._step(base_state, q, command, float(t))
        except Exception as exc:  # noqa: BLE001 - the controller must not raise
            try:
                self.qp.solver.warm_start(x=np.zeros(self.qp.n), y=np.zeros(self.qp.m))
            except Exception:  # noqa: BLE001
                pass
            out = self._emergency(base_state, q, command, t, f"{type(exc).__name__}: {exc}")
        out.cycle_time_s = time.perf_counter() - t_start
        return out

    def _parse(self, base: BaseState, q: Any):
        p = np.array(base.position, dtype=float).reshape(3)
        v = np.array(base.lin_vel_world, dtype=float).reshape(3)
        if base.quat_wxyz is not None:
            quat = np.array(base.quat_wxyz, dtype=float).reshape(4)
            R = quaternion_to_rotation_matrix(quat)
            rpy = rotation_matrix_to_rpy(R)
            quat /= math.sqrt(float(quat @ quat))
        elif base.rpy is not None:
            rpy = np.array(base.rpy, dtype=float).reshape(3)
            R = rpy_to_rotation_matrix(rpy)
            quat = rotation_matrix_to_quaternion(R)
        else:
            raise ValueError("base state needs quat_wxyz or rpy")
        if base.ang_vel_world is not None:
            w = np.array(base.ang_vel_world, dtype=float).reshape(3)
        elif base.ang_vel_body is not None:
            w = R @ np.asarray(base.ang_vel_body, dtype=float).reshape(3)
        else:
            raise ValueError("base state needs ang_vel_world or ang_vel_body")
        qv = np.array(q, dtype=float).reshape(NUM_JOINTS)
        chk = float(p.sum() + v.sum() + w.sum() + qv.sum() + rpy.sum() + R.sum())
        if not math.isfinite(chk):
            raise ValueError("non-finite base state or joint positions")
        return p, v, R, rpy, quat, w, qv

    def _step(self, base: BaseState, q_in: Any, command: Any, t: float) -> ControllerOutput:
        """One cycle: measured state -> gait -> feet and joint references -> horizon -> QP ->
        forces and ``tau_ff`` (the steps below, in that order)."""
        if not math.isfinite(t):
            raise ValueError("non-finite time")
        cfg = self.cfg
        p, v, R, rpy, quat, w, q = self._parse(base, q_in)
        cmd, clamped = self.clamp_command(command)
        gs = self.gait.evaluate(t, cfg.gait.stand_when_idle and self.gait.is_idle(cmd))
        contact = gs.contact
        yaw = float(rpy[2])
        cy, sy = math.cos(yaw), math.sin(yaw)
        v_cmd_w = np.array([cy * cmd[0] - sy * cmd[1], sy * cmd[0] + cy * cmd[1], 0.0])
        feet_meas, J_meas, kin_handle = self._kin.feet(p, R, quat, q)
        self._update_foot_memory(feet_meas, contact, t)
        footholds, foot_ref, foot_vel = self._foot_references(p, yaw, v, v_cmd_w, float(cmd[2]), gs)
        if cfg.joint_reference_base == "reference":
            p_ik = np.array([p[0], p[1], cfg.mpc.desired_height])
            R_ik = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        else:
            p_ik, R_ik = p, R
        q_ref, dq_ref = self._joint_references(p, v, R, w, foot_ref, foot_vel, J_meas, p_ik, R_ik)
        grf, status, res, states, grf_h, tight, detail = self._solve_horizon(
            p, v, R, rpy, w, cmd, gs, feet_meas, footholds, t)
        tau = self._kin.torques(kin_handle, J_meas, R, grf).reshape(NUM_LEGS, 3)
        tau[~contact] = 0.0
        self._applied_grf_sum = grf.sum(axis=0)
        return ControllerOutput(
            t=t,
            grf_world=grf,
            tau_ff=tau.reshape(NUM_JOINTS),
            q_ref=q_ref,
            dq_ref=dq_ref,
            contact=contact.copy(),
            phase_time_left=gs.phase_time_left.copy(),
            swing_fraction=gs.swing_fraction,
            foot_position_ref=foot_ref,
            foot_velocity_ref=foot_vel,
            base_position_ref=np.array([p[0], p[1], cfg.mpc.desired_height]),
            base_rpy_ref=np.array([0.0, 0.0, yaw]),
            base_lin_vel_ref=v_cmd_w,
            base_ang_vel_ref=np.array([0.0, 0.0, float(cmd[2])]),
            command=cmd,
            command_clamped=clamped,
            status=status,
            qp_status=res.status,
            solve_time_s=res.run_time_s,
            cycle_time_s=0.0,
            iterations=res.iterations,
            standing=gs.standing,
            grf_horizon=grf_h,
            state_horizon=states,
            tightening=self._zero_t.copy() if tight is None else tight,
            detail=detail,
        )

    def _update_foot_memory(self, feet_meas: np.ndarray, contact: np.ndarray, t: float) -> None:
        """Anchor (touchdown) and lift-off positions of the feet, world (4, 3), m."""
        mem = self._mem
        if not mem.valid or t < mem.prev_t:
            mem.anchor = feet_meas.copy()
            mem.liftoff = feet_meas.copy()
            mem.prev_contact = contact.copy()
            mem.valid = True
        else:
            td = contact & ~mem.prev_contact
            lo = ~contact & mem.prev_contact
            if td.any():
                mem.anchor[td] = feet_meas[td]
            if lo.any():
                mem.liftoff[lo] = feet_meas[lo]
            mem.prev_contact = contact.copy()
        mem.prev_t = t

    def _foot_references(self, p, yaw: float, v, v_cmd_w, wz: float, gs: GaitState):
        """(footholds, foot position references, foot velocity references), world (4, 3):
        stance feet at their anchors, swing feet on their trajectory to the foothold."""
        cfg, mem = self.cfg, self._mem
        footholds = self.planner.footholds(p, yaw, v, v_cmd_w, wz, gs.phase_time_left, mem.liftoff[:, 2])
        sw_pos, sw_vel = swing_trajectory(
            mem.liftoff, footholds, gs.swing_fraction, cfg.gait.swing_time, cfg.footholds.swing_apex_height
        )
        c3 = gs.contact[:, None]
        return footholds, np.where(c3, mem.anchor, sw_pos), np.where(c3, 0.0, sw_vel)

    def _solve_horizon(self, p, v, R, rpy, w, cmd, gs: GaitState, feet_meas, footholds, t: float):
        """Reference trajectory and linearisation over the horizon, chance tightening, the QP;
        (grf (4, 3), status, QP result, state horizon, force horizon, tightening, detail)."""
        cfg, mpc, N = self.cfg, self.cfg.mpc, self.N
        vx, vy, wz = float(cmd[0]), float(cmd[1]), float(cmd[2])
        yaw = float(rpy[2])
        contact = gs.contact
        # --- MPC reference trajectory (steps 1..N) and linearisation (steps 0..N-1)
        com_w = R @ self.com_b
        p_com = p + com_w
        v_com = v + cross3(w, com_w)
        x0 = np.concatenate([rpy, p_com, w, v_com])
        external_force = (None if self.force_observer is None
                          else self.force_observer.update(t, v_com, self._applied_grf_sum))
        yaw_ref = yaw + wz * self._k1_dt  # steps 1..N
        c_ref, s_ref = np.cos(yaw_ref), np.sin(yaw_ref)
        v_ref = np.zeros((N, 3))
        v_ref[:, 0] = c_ref * vx - s_ref * vy
        v_ref[:, 1] = s_ref * vx + c_ref * vy
        x_ref = np.zeros((N, NX))
        x_ref[:, 2] = yaw_ref
        x_ref[:, 3:5] = p_com[:2] + np.cumsum(v_ref[:, :2], axis=0) * self.dt
        x_ref[:, 5] = mpc.desired_height + self.com_b[2]
        x_ref[:, 8] = wz
        x_ref[:, 9:12] = v_ref
        yaw_lin = yaw + wz * self._k_dt  # steps 0..N-1 (linearisation yaw)
        p_lin = np.empty((N, 3))
        p_lin[0] = p_com
        p_lin[1:] = x_ref[:-1, 3:6]
        # Foot positions over the horizon: stance feet where they are, swing feet
        # at their footholds from touchdown on.
        cseq = gs.contact_sequence
        feet_now = np.where(contact[:, None], feet_meas, footholds)
        r = feet_now[None, :, :] - p_lin[:, None, :]
        Rz, A_rw, B_w, B_rpy, r_yaw, Bw_yaw = self.model.blocks_with_yaw_frame(yaw_lin, r)
        # --- chance-constraint tightening
        if cfg.chance.chance_constrained:
            U_prev = self._last_U if (self._last_U is not None and t - self._last_t <= cfg.fallback_max_age) \
                else self._static_plan(cseq)
            tight = self.chance.tighten(cseq, Rz, r, U_prev, wz * self.dt, r_yaw, Bw_yaw)
        else:
            tight = None
        # --- solve
        self.qp.set_problem(A_rw, B_w, B_rpy, x0, x_ref, -self.g, cseq, tight, external_force)
        res = self.qp.solve()
        if res.usable(cfg.qp.max_accepted_residual):
            states, U = self.qp.unpack(res.x)  # fresh arrays (res.x is a copy)
            U[~cseq] = 0.0  # swing feet: exactly zero (they are zero to solver tolerance)
            grf = project_forces(U[0], contact, mpc.friction_coefficient, mpc.f_min, self.f_max,
                                 None if tight is None else tight[0])
            status = MpcStatus.SOLVED if res.status == QpStatus.SOLVED else MpcStatus.SOLVED_INACCURATE
            self._last_U = U.copy()
            self._last_t = t
            return grf, status, res, states, U, tight, ""
        grf, status = self._fallback_forces(t, contact)
        self.qp.solver.warm_start(x=np.zeros(self.qp.n), y=np.zeros(self.qp.m))
        grf_h = np.zeros((N, NUM_LEGS, 3))
        grf_h[0] = grf
        return grf, status, res, self._nan_states.copy(), grf_h, tight, f"qp {res.status.name}"

    def _joint_references(self, p, v, R, w, foot_ref, foot_vel, J_meas, p_ik, R_ik
                          ) -> tuple[np.ndarray, np.ndarray]:
        """``q_ref`` by IK of the foot references relative to the base pose ``p_ik``,
        ``R_ik`` (``CcmpcConfig.joint_reference_base``); ``dq_ref`` from the foot
        velocities relative to the measured base ``p``, ``v``, ``R``, ``w``, with the
        leg Jacobians at the measured ``q``; both clipped to the joint position /
        velocity limits (``constants``)."""
        if self._joint_kernel is not None:
            fast = self._joint_kernel(foot_ref, foot_vel, p, v, R, w, J_meas, p_ik, R_ik)
            if fast is not None:
                return fast
        return self._joint_references_numpy(p, v, R, w, foot_ref, foot_vel, J_meas, p_ik, R_ik)

    def _joint_references_numpy(self, p, v, R, w, foot_ref, foot_vel, J_meas, p_ik, R_ik
                                ) -> tuple[np.ndarray, np.ndarray]:
        """``_joint_references`` in NumPy: every case (the compiled kernel's reference)."""
        rel_b = (foot_ref - p_ik).dot(R_ik)  # rows R_ik^T (foot - p_ik)
        rel_w = foot_ref - p
        try:
            q_ref = lk.inverse_kinematics(rel_b)
        except lk.UnreachableFootError:
            q_ref = lk.inverse_kinematics(rel_b, clamp=True)
        # Foot velocity relative to the base, base frame: R^T (v_foot - v - w x rel).
        wx, wy, wz = float(w[0]), float(w[1]), float(w[2])
        SwT = np.array([[0.0, wz, -wy], [-wz, 0.0, wx], [wy, -wx, 0.0]])  # [w]x^T
        v_rel_b = (foot_vel - v - rel_w.dot(SwT)).dot(R)
        try:
            dq = np.linalg.solve(J_meas, v_rel_b[:, :, None]).reshape(NUM_JOINTS)
            ok = float(np.abs(dq).max()) < joint_reference_kernel.SINGULAR_DQ
        except np.linalg.LinAlgError:
            ok = False
        if not ok:  # (near) singular leg: damped least squares
            dq = lk.joint_velocities_from_foot_velocities(q_ref, v_rel_b)
        # References stay within the joint position and velocity limits (the IK
        # is purely geometric; fast swings of far footholds can ask for more).
        np.clip(q_ref, JOINT_LOWER_LIMITS, JOINT_UPPER_LIMITS, out=q_ref)
        np.clip(dq, -JOINT_VELOCITY_LIMIT, JOINT_VELOCITY_LIMIT, out=dq)
        return q_ref, dq

    def _fallback_forces(self, t: float, contact: np.ndarray) -> tuple[np.ndarray, MpcStatus]:
        mpc = self.cfg.mpc
        if self._last_U is not None and 0.0 <= t - self._last_t <= self.cfg.fallback_max_age:
            j = int((t - self._last_t) / self.dt + 1e-9)
            if j < self.N:
                f = self._last_U[j].copy()
                if np.all(np.isfinite(f)):
                    f = project_forces(f, contact, mpc.friction_coefficient, mpc.f_min, self.f_max, None)
                    return f, MpcStatus.FALLBACK_PREVIOUS
        return self.static_forces(contact), MpcStatus.FALLBACK_STATIC

    def _safe_gait(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(contact, phase time left, swing fraction) at ``t``; all feet in stance if the gait
        cannot be evaluated."""
        try:
            gs = self.gait.evaluate(t, False)
            return gs.contact.copy(), gs.phase_time_left.copy(), gs.swing_fraction
        except Exception:  # noqa: BLE001
            return np.ones(NUM_LEGS, dtype=bool), np.zeros(NUM_LEGS), np.zeros(NUM_LEGS)

    def _safe_static_torques(self, base: BaseState, q_in: Any, contact: np.ndarray, grf: np.ndarray):
        """(tau_ff (12,), q_ref (12,), base position reference (3,), yaw, feet (4, 3)) of the
        static forces ``grf``, from the measured state where it can be read; zero torques,
        the default pose and the origin where it cannot."""
        try:
            p, v, R, rpy, quat, w, q = self._parse(base, q_in)
            feet, J, handle = self._kin.feet(p, R, quat, q)
            tau = np.asarray(self._kin.torques(handle, J, R, grf), dtype=float).reshape(NUM_LEGS, 3)
            tau[~contact] = 0.0
            tau = tau.reshape(NUM_JOINTS)
            if not np.all(np.isfinite(tau)):
                tau = np.zeros(NUM_JOINTS)
            return tau, q.copy(), np.array([p[0], p[1], self.cfg.mpc.desired_height]), float(rpy[2]), feet
        except Exception:  # noqa: BLE001
            return (np.zeros(NUM_JOINTS), DEFAULT_JOINT_POSITIONS.copy(),
                    np.array([0.0, 0.0, self.cfg.mpc.desired_height]), 0.0, np.zeros((NUM_LEGS, 3)))

    def _emergency(self, base: BaseState, q_in: Any, command: Any, t: Any, reason: str) -> ControllerOutput:
        """Static fallback output for invalid inputs or an internal error (never raises)."""
        self._applied_grf_sum = None  # what the emergency output applies is not the plan
        try:
            tf = float(t)
        except Exception:  # noqa: BLE001
            tf = 0.0
        tf = tf if math.isfinite(tf) else 0.0
        contact, ptl, swf = self._safe_gait(tf)
        try:
            cmd, clamped = self.clamp_command(command)
        except Exception:  # noqa: BLE001
            cmd, clamped = np.zeros(3), True
        grf = self.static_forces(contact)
        tau, q_ref, pos_ref, yaw, feet = self._safe_static_torques(base, q_in, contact, grf)
        return ControllerOutput(
            t=tf,
            grf_world=grf,
            tau_ff=tau,
            q_ref=q_ref,
            dq_ref=np.zeros(NUM_JOINTS),
            contact=contact,
            phase_time_left=ptl,
            swing_fraction=swf,
            foot_position_ref=np.asarray(feet, dtype=float).copy(),
            foot_velocity_ref=np.zeros((NUM_LEGS, 3)),
            base_position_ref=pos_ref,
            base_rpy_ref=np.array([0.0, 0.0, yaw]),
            base_lin_vel_ref=np.zeros(3),
            base_ang_vel_ref=np.zeros(3),
            command=cmd,
            command_clamped=clamped,
            status=MpcStatus.FALLBACK_STATIC,
            qp_status=None,
            solve_time_s=0.0,
            cycle_time_s=0.0,
            iterations=0,
            standing=False,
            grf_horizon=np.zeros((self.N, NUM_LEGS, 3)),
            state_horizon=self._nan_states.copy(),
            tightening=self._zero_t.copy(),
            detail=reason,
        )
