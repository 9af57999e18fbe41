"""Configuration of the CCMPC: typed dataclasses with documented defaults.

The node fills ``CcmpcConfig`` from its ``ros__parameters`` YAML with
``go2_common.config.config_from_dict`` (nested dataclasses are nested mappings,
e.g. ``mpc.horizon``).  Every field is a YAML-friendly type (float, int, bool,
str, tuple of floats); validation happens in ``__post_init__`` and raises
``CcmpcConfigError`` (a ``ValueError``).

Robot inertial parameters are *not* configuration: they come from the robot
model (``RobotParams.from_model``, pinocchio model of the MJCF, one source of
truth) and are passed to ``CcmpcController`` next to the config.

Units: SI (m, s, kg, N, rad).  Leg order everywhere: FR, FL, RR, RL
(``go2_common.constants.LEG_NAMES``).

Where the defaults come from
----------------------------
The paper uses "the code and parameters of CCMPC the same as in the original
work" (Trivedi et al. 2025, RA-L; their reference implementation,
``convex_mpc_controller/controller_configs.py``, trot).  The defaults are those
values, except where the paper itself says otherwise, where the robot differs,
and for two measured Go2 deviations:

* Gait, horizon, dt, swing apex: the paper (trot, 0.4 s cycle, duty 0.5, N = 10,
  dt = 0.02 s to match the policy step, apex 0.08 m).  The original runs
  dt = 0.025 s and a 0.364 s trot on a 12 kg Go1.  Desired height 0.30 m (Go2).
* Cost: the original's ``Q`` for position, velocity and yaw rate (z 500, vx 20,
  vy 5, wz 1, vz 1e-6, x = y = 0) and ``R = 1e-6 I``.
* Go2 deviation 1, attitude weights: roll/pitch 2, yaw 10, wx/wy 0.1 (the
  original: 0.2, 0.2, 0, 0.2, 0.2).  With the original's, the MPC alone in MuJoCo
  wobbles (yaw-rate std 0.23 rad/s against 0.10) and falls under a 40 N push.
* Go2 deviation 2, friction 0.6 (the original: 0.4, which caps the planned
  horizontal force at 0.4 m g = 60 N; the simulated ground is 0.6-1.0).  Only
  both deviations together let the MPC alone walk on under a sustained 60 N
  backward push (docs/ccmpc.md).
* ``fz`` in ``[0, 10 m g]`` (``f_max_weight_multiple``).
* Chance constraints: alpha = 0.95, maxima as 3 sigma; inertia errors (0.02,
  0.06, 0.06) kg m^2, mass 15 kg, foot position 0.36 m per axis, additive
  velocity errors (0.5, 0.2, 0.01) rad/s and m/s; the feedback gain is the DARE
  gain of the four-foot velocity sub-model with ``Q = diag(1e-6, 1e-6, 1e-6,
  10, 1e-6, 1e-6)``, ``R = 1e-3 I`` (``chance.ChanceTightener``).

Named ablations (nested overrides of the defaults, also as YAML files under
``src/ccmpc_node/config/ablations/``): ``ORIGINAL_CCMPC_OVERRIDES`` (the
original's attitude weights and friction, i.e. no Go2 deviation) and
``V1_TUNED_OVERRIDES`` (this project's earlier values: MIT Cheetah weights
re-tuned for the Go2, f_max 150 N, 5 kg / 6 cm errors, finite-horizon LQR gains
per contact plan).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from go2_common.constants import GRAVITY, NUM_LEGS, THIGH_OFFSET_Y

from .errors import CcmpcConfigError, RobotModelError

#: Size of the SRBD state ``[rpy(3), p(3), omega(3), v(3), g_state(1)]``.
STATE_DIM = 13
#: Inputs: the four feet's ground reaction forces, world frame, leg-major.
INPUT_DIM = 3 * NUM_LEGS


def _check(cond: bool, msg: str) -> None:
    if not cond:
        raise CcmpcConfigError(msg)


def _finite(*values: float) -> bool:
    return all(math.isfinite(float(v)) for v in values)


@dataclass
class GaitConfig:
    """Periodic gait (default: trot).

    A leg's phase is ``phi = (t / cycle_time + phase_offset) mod 1``; the leg is in
    stance for ``phi < duty_factor`` and in swing otherwise.  With the default
    offsets FR and RL touch down at ``t = 0`` while FL and RR lift off.
    """

    #: Gait period, s.
    cycle_time: float = 0.4
    #: Fraction of the cycle a leg is in stance.
    duty_factor: float = 0.5
    #: Phase offsets (fraction of a cycle) per leg, FR, FL, RR, RL (trot: FR+RL, FL+RR).
    phase_offsets: tuple[float, float, float, float] = (0.0, 0.5, 0.5, 0.0)
    #: With a (near) zero command use all-stance (standing) instead of trotting in
    #: place.  Off by default so the online gait matches the reference dataset,
    #: whose zero-command entry trots in place.
    stand_when_idle: bool = False
    #: A command is "idle" when ``max(|vx|, |vy|, |wz|)`` is below this.
    idle_command_threshold: float = 0.02

    def __post_init__(self) -> None:
        self.phase_offsets = tuple(float(x) for x in self.phase_offsets)  # type: ignore[assignment]
        _check(len(self.phase_offsets) == NUM_LEGS, "gait.phase_offsets needs 4 values")
        _check(_finite(self.cycle_time) and self.cycle_time > 0.0, "gait.cycle_time must be > 0")
        _check(0.0 < self.duty_factor <= 1.0, "gait.duty_factor must be in (0, 1]")
        _check(_finite(*self.phase_offsets), "gait.phase_offsets must be finite")
        _check(self.idle_command_threshold >= 0.0, "gait.idle_command_threshold must be >= 0")

    @property
    def stance_time(self) -> float:
        return self.cycle_time * self.duty_factor

    @property
    def swing_time(self) -> float:
        return self.cycle_time * (1.0 - self.duty_factor)


@dataclass
class FootholdConfig:
    """Raibert foothold heuristic and swing trajectory.

    Foothold (world frame, per swing leg, evaluated at touchdown)::

        p = p_hip(t_td) + v T_stance / 2 + k (v - v_cmd) + 0.5 (h / g) (v x omega_cmd)

    ``p_hip(t_td)``: the leg's nominal foot point (hip joint shifted laterally by
    ``foot_lateral_offset``), projected to touchdown with the commanded twist;
    ``v``: measured base velocity (world, xy); ``h``: desired height.  The
    centrifugal term uses ``h / g`` (MIT Cheetah, dimensionally a time squared;
    ``sqrt(h/g)`` would give a velocity, not a length).
    """

    #: Swing apex height above the higher of lift-off and touchdown points, m.
    swing_apex_height: float = 0.08
    #: Raibert velocity-feedback gain ``k``, s.
    velocity_gain: float = 0.03
    #: Use the centrifugal (turning) term.
    centrifugal_term: bool = True
    #: Largest |x| and |y| offset of a foothold from its nominal foot point, m.
    max_foothold_offset: float = 0.15
    #: Lateral offset of the nominal foot point from the hip joint, m (the thigh
    #: joint offset, so the nominal stance is the default pose's footprint).
    foot_lateral_offset: float = THIGH_OFFSET_Y

    def __post_init__(self) -> None:
        _check(self.swing_apex_height >= 0.0, "footholds.swing_apex_height must be >= 0")
        _check(self.velocity_gain >= 0.0, "footholds.velocity_gain must be >= 0")
        _check(self.max_foothold_offset > 0.0, "footholds.max_foothold_offset must be > 0")


@dataclass
class MpcConfig:
    """Convex MPC on the single-rigid-body model (Di Carlo et al. 2018).

    State ``x = [rpy(3), p_com(3), omega_world(3), v_com(3), g_state]`` with
    ``g_state = -g`` constant, inputs the 12 GRFs in the world frame.  The model
    is linearised about the reference yaw of each horizon step and discretised
    with ``discretization`` ("zoh": exact zero-order hold of the linearised model,
    which is nilpotent so ``expm`` has three terms; "euler": forward Euler).

    Cost ``sum_{k=1..N} |x_k - x_ref,k|^2_Q + sum_{k=0..N-1} |u_k - u_ref,k|^2_R``
    with ``Q = diag(state_weights)``, ``R = force_weight I`` and ``u_ref`` per
    ``force_reference``.
    """

    horizon: int = 10
    dt: float = 0.02
    #: Desired height of the base origin above the ground, m.
    desired_height: float = 0.30
    #: Diagonal of Q: roll, pitch, yaw, x, y, z, wx, wy, wz, vx, vy, vz, g_state: the
    #: original CCMPC's trot weights with this project's Go2 attitude weights (roll,
    #: pitch, yaw, wx, wy; see the module docstring).
    state_weights: tuple[float, ...] = (
        2.0, 2.0, 10.0,
        0.0, 0.0, 500.0,
        0.1, 0.1, 1.0,
        20.0, 5.0, 1e-6,
        0.0,
    )
    #: R = force_weight * I (per N^2).
    force_weight: float = 1e-6
    #: Force cost ``|u - u_ref|^2_R``: "static" (``u_ref`` = m g / n_stance on each
    #: stance foot's fz; removes the finite-horizon bias that otherwise plans to
    #: "drop" the robot at the horizon end) or "zero" (the paper's ``|u|^2_R``).
    force_reference: Literal["static", "zero"] = "static"
    #: Friction-pyramid coefficient (|fx|, |fy| <= mu fz); the original's 0.4 caps the
    #: planned horizontal force at 0.4 m g (see the module docstring).
    friction_coefficient: float = 0.6
    #: Normal-force lower bound of a stance foot, N.
    f_min: float = 0.0
    #: Normal-force upper bound of a stance foot, N; 0 = ``f_max_weight_multiple`` m g.
    f_max: float = 0.0
    #: Upper bound as a multiple of the robot's weight when ``f_max`` is 0 (the
    #: original's ``fz_max_scale``).
    f_max_weight_multiple: float = 10.0
    discretization: Literal["zoh", "euler"] = "zoh"
    #: Gravity magnitude, m/s^2.
    gravity: float = GRAVITY

    def f_max_newton(self, mass: float) -> float:
        """The normal-force upper bound for a robot of ``mass`` kg, N."""
        bound = self.f_max if self.f_max > 0.0 else self.f_max_weight_multiple * mass * self.gravity
        return max(bound, self.f_min)

    def __post_init__(self) -> None:
        self.state_weights = tuple(float(x) for x in self.state_weights)
        _check(isinstance(self.horizon, int) and self.horizon >= 1, "mpc.horizon must be an int >= 1")
        _check(_finite(self.dt) and self.dt > 0.0, "mpc.dt must be > 0")
        _check(_finite(self.desired_height) and self.desired_height > 0.0, "mpc.desired_height must be > 0")
        _check(len(self.state_weights) == STATE_DIM, f"mpc.state_weights needs {STATE_DIM} values")
        _check(all(w >= 0.0 and math.isfinite(w) for w in self.state_weights), "mpc.state_weights must be >= 0")
        _check(_finite(self.force_weight) and self.force_weight > 0.0, "mpc.force_weight must be > 0")
        _check(_finite(self.friction_coefficient) and self.friction_coefficient > 0.0, "mpc.friction_coefficient must be > 0")
        _check(_finite(self.f_min, self.f_max, self.f_max_weight_multiple), "mpc.f_min/f_max must be finite")
        _check(self.f_min >= 0.0 and self.f_max >= 0.0, "mpc.f_min and mpc.f_max must be >= 0")
        _check(self.f_max == 0.0 or self.f_min <= self.f_max, "need mpc.f_min <= mpc.f_max")
        _check(self.f_max > 0.0 or self.f_max_weight_multiple > 0.0,
               "mpc.f_max_weight_multiple must be > 0 when mpc.f_max is 0")
        _check(self.discretization in ("zoh", "euler"), "mpc.discretization must be 'zoh' or 'euler'")
        _check(self.force_reference in ("static", "zero"), "mpc.force_reference must be 'static' or 'zero'")
        _check(_finite(self.gravity) and self.gravity > 0.0, "mpc.gravity must be > 0")


@dataclass
class ChanceConfig:
    """Chance constraints after Trivedi et al. 2025 (RA-L).

    Uncertain parameters ``theta = (Ixx, Iyy, Izz, m, r_FR, r_FL, r_RR, r_RL)``
    (16; body-frame diagonal inertia, mass, world foot positions) with
    ``Sigma_theta = diag((max / sigma_multiplier)^2)``; additive noise ``w`` on
    the velocity states ``[omega, v]`` with ``Sigma_w`` built the same way.

    The covariance of the velocity sub-state ``[omega, v]`` (the part of the
    linearised SRBD that the forces act on directly; its transition matrix is the
    identity) is propagated over the horizon in closed loop with a time-varying
    LQR gain ``K_k`` (finite-horizon Riccati recursion of that sub-model over the
    horizon's contact sequence, weights ``lqr_state_weights`` / ``lqr_force_weight``,
    nominal footprint; cached per contact sequence)::

        Sigma_0 = 0    (or Sigma_w with ``tighten_first_step``)
        Sigma_{k+1} = (I - B_k K_k) Sigma_k (I - B_k K_k)^T + C_k Sigma_theta C_k^T + Sigma_w

    ``C_k = d(B_k(theta) u_k)/d theta`` (analytic) at the previous solution's
    forces.  Each stance foot's rows ``g^T f >= 0`` (4 pyramid faces, unilateral)
    become ``g^T f >= t`` with
    ``t = PhiInv(1 - (1 - alpha) / (5 n_contact)) sqrt(g^T K_k Sigma_k K_k^T g)``.
    """

    #: Tighten the constraints (False: nominal MPC, for comparison).
    chance_constrained: bool = True
    #: Joint satisfaction probability of a step's constraints.
    alpha: float = 0.95
    #: Max deviations are this many standard deviations.
    sigma_multiplier: float = 3.0
    #: Max error of the body-frame diagonal inertia, kg m^2 (Trivedi et al. reference code).
    max_inertia_error: tuple[float, float, float] = (0.02, 0.06, 0.06)
    #: Max mass error (unknown payload), kg (the original's max_additional_mass).
    max_mass_error: float = 15.0
    #: Max foot position error x, y, z, m (the original's obstacle height, 36 cm).
    max_foot_position_error: tuple[float, float, float] = (0.36, 0.36, 0.36)
    #: Max additive angular-velocity error per MPC step, rad/s (Trivedi et al.).
    max_angular_velocity_error: tuple[float, float, float] = (0.5, 0.2, 0.01)
    #: Max additive linear-velocity error per MPC step, m/s (Trivedi et al.).
    max_linear_velocity_error: tuple[float, float, float] = (0.5, 0.2, 0.01)
    #: Feedback gain of the covariance propagation: "dare" (the original: the
    #: stationary LQR gain of the velocity sub-model per contact pattern) or
    #: "finite_horizon" (time-varying Riccati recursion over the horizon).
    feedback_gain: Literal["dare", "finite_horizon"] = "dare"
    #: LQR state weights of the covariance feedback gain: wx, wy, wz, vx, vy, vz.
    lqr_state_weights: tuple[float, float, float, float, float, float] = (1e-6, 1e-6, 1e-6, 10.0, 1e-6, 1e-6)
    #: LQR force weight (per N^2).
    lqr_force_weight: float = 1e-3
    #: Upper bound of any single tightening, N (keeps the tightened problem
    #: feasible: the pyramid needs ``mu fz >= t`` with ``fz <= f_max``).  The
    #: original has none; its margins on the Go2 reach ~30 N, so this rarely binds.
    max_tightening: float = 60.0
    #: Start the propagation at ``Sigma_0 = Sigma_w`` (the state estimate's own
    #: uncertainty) instead of 0, so that the applied first-step forces are
    #: tightened too.  Off by default: Trivedi et al.'s reference implementation
    #: uses ``Sigma_0 = 0`` (only the planned steps 1..N-1 are tightened).
    tighten_first_step: bool = False

    def __post_init__(self) -> None:
        for name in (
            "max_inertia_error",
            "max_foot_position_error",
            "max_angular_velocity_error",
            "max_linear_velocity_error",
            "lqr_state_weights",
        ):
            value = tuple(float(x) for x in getattr(self, name))
            setattr(self, name, value)
            _check(all(v >= 0.0 and math.isfinite(v) for v in value), f"chance.{name} must be >= 0")
        _check(len(self.max_inertia_error) == 3, "chance.max_inertia_error needs 3 values")
        _check(len(self.max_foot_position_error) == 3, "chance.max_foot_position_error needs 3 values")
        _check(len(self.max_angular_velocity_error) == 3, "chance.max_angular_velocity_error needs 3 values")
        _check(len(self.max_linear_velocity_error) == 3, "chance.max_linear_velocity_error needs 3 values")
        _check(len(self.lqr_state_weights) == 6, "chance.lqr_state_weights needs 6 values")
        _check(0.0 < self.alpha < 1.0, "chance.alpha must be in (0, 1)")
        _check(_finite(self.sigma_multiplier) and self.sigma_multiplier > 0.0, "chance.sigma_multiplier must be > 0")
        _check(_finite(self.max_mass_error) and self.max_mass_error >= 0.0, "chance.max_mass_error must be >= 0")
        _check(_finite(self.lqr_force_weight) and self.lqr_force_weight > 0.0, "chance.lqr_force_weight must be > 0")
        _check(self.max_tightening >= 0.0, "chance.max_tightening must be >= 0")
        _check(self.feedback_gain in ("dare", "finite_horizon"),
               "chance.feedback_gain must be 'dare' or 'finite_horizon'")

    def sigma_theta_diag(self) -> np.ndarray:
        """Diagonal of Sigma_theta (16,): inertia 3, mass 1, 4 x foot xyz."""
        s = self.sigma_multiplier
        std = np.concatenate(
            [
                np.asarray(self.max_inertia_error),
                [self.max_mass_error],
                np.tile(self.max_foot_position_error, NUM_LEGS),
            ]
        ) / s
        return std**2

    def sigma_w_diag(self) -> np.ndarray:
        """Diagonal of Sigma_w (6,): angular velocity 3, linear velocity 3."""
        std = np.concatenate([self.max_angular_velocity_error, self.max_linear_velocity_error]) / self.sigma_multiplier
        return std**2


@dataclass
class QpConfig:
    """OSQP settings (osqp 1.x names).

    Tolerances: OSQP's ``eps_abs``/``eps_rel`` on the QP as posed in
    ``qp.MpcQp``: state units for the dynamics rows, force rows in units of
    ``force_scale`` (100 N), so 1e-3 is ~0.1 N on the GRFs.  Measured on
    closed-loop trot roll-outs against a 1e-7 solution: first-step GRF error
    median ~0.05 N, p95 ~0.4 N, at ~10 warm-started iterations (median).
    ``scaling``: OSQP's Ruiz equilibration is not needed because ``MpcQp``
    pre-scales the forces, and it would cost ~40 us in every matrix update.

    Caps: ``max_iter`` bounds the work of a solve (~8 us per iteration here).
    ``time_limit_s`` (0 = disabled, the default) would make results depend on
    CPU load, which lockstep mode must not; set it (e.g. 0.0015) for realtime
    mode.  A capped solve is still used if its primal residual is below
    ``max_accepted_residual``, otherwise the controller falls back.
    """

    eps_abs: float = 1e-3
    eps_rel: float = 1e-3
    max_iter: int = 200
    time_limit_s: float = 0.0
    rho: float = 0.1
    sigma: float = 1e-6
    #: ADMM over-relaxation.
    relaxation: float = 1.6
    #: Check termination every this many iterations.
    check_termination: int = 5
    adaptive_rho: bool = True
    #: Ruiz scaling iterations (0: the QP's forces are pre-scaled to O(1) by
    #: ``qp.MpcQp``; each iteration costs time in every matrix update).
    scaling: int = 0
    polishing: bool = False
    warm_starting: bool = True
    #: Accept "solved inaccurate" / "max iter" / "time limit" iterates whose
    #: primal residual is below this (state units and N).
    max_accepted_residual: float = 0.5

    def __post_init__(self) -> None:
        _check(self.eps_abs >= 0.0 and self.eps_rel >= 0.0, "qp.eps_abs/eps_rel must be >= 0")
        _check(self.eps_abs > 0.0 or self.eps_rel > 0.0, "qp.eps_abs or qp.eps_rel must be > 0")
        _check(isinstance(self.max_iter, int) and self.max_iter >= 1, "qp.max_iter must be an int >= 1")
        _check(_finite(self.time_limit_s) and self.time_limit_s >= 0.0, "qp.time_limit_s must be >= 0")
        _check(self.rho > 0.0 and self.sigma > 0.0, "qp.rho and qp.sigma must be > 0")
        _check(0.0 < self.relaxation < 2.0, "qp.relaxation must be in (0, 2)")
        _check(isinstance(self.check_termination, int) and self.check_termination >= 1, "qp.check_termination must be >= 1")
        _check(isinstance(self.scaling, int) and self.scaling >= 0, "qp.scaling must be an int >= 0")
        _check(self.max_accepted_residual > 0.0, "qp.max_accepted_residual must be > 0")

    def osqp_settings(self) -> dict[str, Any]:
        return {
            "eps_abs": self.eps_abs,
            "eps_rel": self.eps_rel,
            "max_iter": self.max_iter,
            "time_limit": self.time_limit_s if self.time_limit_s > 0.0 else 1e10,
            "rho": self.rho,
            "sigma": self.sigma,
            "alpha": self.relaxation,
            "check_termination": self.check_termination,
            "adaptive_rho": int(self.adaptive_rho),
            "scaling": self.scaling,
            "polishing": int(self.polishing),
            "warm_starting": int(self.warm_starting),
            "verbose": 0,
        }


@dataclass
class CommandLimits:
    """Command box; commands are clamped into it (the reference dataset grid)."""

    vx: tuple[float, float] = (-0.5, 1.0)
    vy: tuple[float, float] = (-0.5, 0.5)
    wz: tuple[float, float] = (-1.0, 1.0)

    def __post_init__(self) -> None:
        for name in ("vx", "vy", "wz"):
            lo, hi = (float(v) for v in getattr(self, name))
            setattr(self, name, (lo, hi))
            _check(_finite(lo, hi) and lo <= hi, f"command_limits.{name} must be finite with lo <= hi")

    def __str__(self) -> str:
        return ", ".join(f"{name} [{lo:g}, {hi:g}]" for name, (lo, hi) in
                         (("vx", self.vx), ("vy", self.vy), ("wz", self.wz)))

    def lower(self) -> np.ndarray:
        return np.array([self.vx[0], self.vy[0], self.wz[0]])

    def upper(self) -> np.ndarray:
        return np.array([self.vx[1], self.vy[1], self.wz[1]])


@dataclass
class ExternalForceConfig:
    """The MPC's external horizontal force estimate (``disturbance.py``; beyond the paper,
    so off by default)."""

    enabled: bool = False
    #: Low-pass time constant of the estimate, s (longer than the 0.4 s gait cycle).
    time_constant_s: float = 0.5
    #: Largest estimated horizontal force, N (a bound against a runaway estimate).
    max_force_n: float = 120.0
    #: Ticks further apart than this restart the estimate's difference, s.
    max_tick_gap_s: float = 0.05

    def __post_init__(self) -> None:
        _check(isinstance(self.enabled, bool), "external_force.enabled must be a bool")
        _check(_finite(self.time_constant_s) and self.time_constant_s > 0.0,
               "external_force.time_constant_s must be > 0")
        _check(_finite(self.max_force_n) and self.max_force_n > 0.0, "external_force.max_force_n must be > 0")
        _check(_finite(self.max_tick_gap_s) and self.max_tick_gap_s > 0.0,
               "external_force.max_tick_gap_s must be > 0")


@dataclass
class CcmpcConfig:
    """Everything the CCMPC needs except the robot's inertial parameters."""

    gait: GaitConfig = field(default_factory=GaitConfig)
    footholds: FootholdConfig = field(default_factory=FootholdConfig)
    mpc: MpcConfig = field(default_factory=MpcConfig)
    chance: ChanceConfig = field(default_factory=ChanceConfig)
    qp: QpConfig = field(default_factory=QpConfig)
    #: External-force estimate in the MPC model (``disturbance.py``; off: the paper's MPC).
    external_force: ExternalForceConfig = field(default_factory=ExternalForceConfig)
    command_limits: CommandLimits = field(default_factory=CommandLimits)
    #: A failed solve may reuse the last good solution (shifted in time) if it is
    #: at most this old, s; otherwise the static force distribution is used.
    fallback_max_age: float = 0.1
    #: Base pose that ``q_ref`` is computed against (IK of the foot references):
    #: "measured" (the estimate) or "reference" (the measured x, y and yaw at the
    #: desired height with zero roll and pitch, so that a tilted or sunk base gets
    #: joint references that bring it back).  ``dq_ref`` stays relative to the
    #: measured base.
    joint_reference_base: Literal["measured", "reference"] = "measured"

    def __post_init__(self) -> None:
        _check(_finite(self.fallback_max_age) and self.fallback_max_age >= 0.0, "fallback_max_age must be >= 0")
        _check(self.joint_reference_base in ("measured", "reference"),
               "joint_reference_base must be 'measured' or 'reference'")


#: The original CCMPC exactly (no Go2 deviation), as nested overrides of the defaults
#: (``config_from_dict`` layout): its attitude weights and friction 0.4.
ORIGINAL_CCMPC_OVERRIDES: dict[str, Any] = {
    "mpc": {
        "state_weights": [0.2, 0.2, 0.0, 0.0, 0.0, 500.0, 0.2, 0.2, 1.0, 20.0, 5.0, 1e-6, 0.0],
        "friction_coefficient": 0.4,
    },
}

#: This project's CCMPC values before it took the original's (a named ablation), as
#: nested overrides of the defaults (``config_from_dict`` layout).
V1_TUNED_OVERRIDES: dict[str, Any] = {
    "mpc": {
        "state_weights": [2.0, 2.0, 10.0, 2.0, 2.0, 50.0, 0.1, 0.1, 0.3, 1.0, 1.0, 0.2, 0.0],
        "force_weight": 1e-5,
        "friction_coefficient": 0.6,
        "f_max": 150.0,
    },
    "chance": {
        "max_mass_error": 5.0,
        "max_foot_position_error": [0.06, 0.06, 0.06],
        "feedback_gain": "finite_horizon",
        "lqr_state_weights": [1.0, 1.0, 1.0, 10.0, 10.0, 10.0],
        "lqr_force_weight": 1e-2,
        "max_tightening": 30.0,
    },
}


@dataclass(frozen=True)
class RobotParams:
    """Inertial parameters of the single rigid body.

    Attributes:
        mass: total mass, kg.
        inertia_body: (3, 3) composite rotational inertia about the CoM, base frame, kg m^2.
        com_offset_base: (3,) CoM position relative to the base origin, base frame, m.
    """

    mass: float
    inertia_body: np.ndarray
    com_offset_base: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        inertia = np.array(self.inertia_body, dtype=float)
        if inertia.shape == (3,):
            inertia = np.diag(inertia)
        com = np.array(self.com_offset_base, dtype=float).reshape(-1)
        if not (math.isfinite(self.mass) and self.mass > 0.0):
            raise RobotModelError(f"mass must be finite and > 0, got {self.mass!r}")
        if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
            raise RobotModelError("inertia_body must be a finite (3, 3) matrix or (3,) diagonal")
        inertia = 0.5 * (inertia + inertia.T)
        if np.min(np.linalg.eigvalsh(inertia)) <= 0.0:
            raise RobotModelError("inertia_body must be positive definite")
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise RobotModelError("com_offset_base must be a finite (3,) vector")
        inertia.setflags(write=False)
        com.setflags(write=False)
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "inertia_body", inertia)
        object.__setattr__(self, "com_offset_base", com)

    @property
    def inertia_diag(self) -> np.ndarray:
        return np.diag(self.inertia_body).copy()

    @classmethod
    def from_model(cls, model: Any, q: np.ndarray | None = None) -> "RobotParams":
        """Read mass, composite inertia and CoM from the pinocchio robot model.

        ``model`` is a ``go2_common.kinematics.Go2Model`` (pinocchio, from the MJCF):
        ``total_mass``, and the composite inertia about the CoM and the CoM (base
        frame) at the default pose (``default_inertia_base``, ``default_com_base``)
        or at ``q`` (12, motor order) via ``composite_inertia(q)``.
        """
        try:
            mass = float(model.total_mass)
            if q is None:
                com = np.asarray(model.default_com_base, dtype=float)
                inertia = np.asarray(model.default_inertia_base, dtype=float)
            else:
                com, inertia = model.composite_inertia(np.asarray(q, dtype=float))
        except (AttributeError, TypeError, ValueError) as exc:
            raise RobotModelError(f"cannot read mass properties from {model!r}: {exc}") from exc
        return cls(mass=mass, inertia_body=inertia, com_offset_base=com)
