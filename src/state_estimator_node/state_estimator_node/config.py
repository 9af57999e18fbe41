"""Typed configuration of the state estimator node (estimator + LLC + safety).

One YAML file per node (``ros__parameters``), loaded with
``go2_common.config.load_config``; nested sections map to nested dataclasses
(``kalman.process_noise_velocity`` as a flat ROS parameter).  Every field has a
default, a unit and a one-line meaning below.  Noise values are *variances*
(squared units), process noises are variance *rates* (the per-step ``Q`` block is
``value * dt``), as in the MIT Cheetah estimator whose values are the defaults.

Sources of the defaults:

* [CHEETAH] MIT Cheetah-Software ``LinearKFPositionVelocityEstimator``
  (Bledt et al. 2018): ``Q0 = dt/20 * 0.02`` (position), ``dt * 9.8/20 * 0.02``
  (velocity), ``dt * 0.002`` (feet); ``R`` 0.001 (foot position), 0.1 (foot
  velocity), 0.001 (foot height); swing inflation ``1 + (1 - trust) * 100``;
  trust window 0.3 of the stance phase.
* [GO2] ``go2_common.constants`` (gains, foot radius, control tick).
* [DESIGN] ``docs/architecture.md`` (Gait): trot with 0.4 s cycle and 0.5 duty -> 0.2 s stance.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

from go2_common.config import load_config
from go2_common.controllers import LLC_VARIANTS
from go2_common.constants import CONTROL_DT, FOOT_RADIUS, JOINT_DAMPING, JOINT_VELOCITY_LIMIT, LLC_KD, LLC_KP

ControllerVariant = Literal["ours", "baseline", "baseline_dr", "mpc_pd"]  #: go2_common.controllers
CONTROLLER_VARIANTS: tuple[str, ...] = LLC_VARIANTS


def _positive(name: str, value: float) -> None:
    if not value > 0.0:
        raise ValueError(f"{name} must be > 0, got {value!r}")


def _non_negative(name: str, value: float) -> None:
    if not value >= 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")


@dataclasses.dataclass
class KalmanConfig:
    """Linear Kalman filter (state: base position, base velocity, 4 foot positions; world)."""

    #: Nominal tick length, s.  ``dt`` of one predict step is ``(tick - last_tick) * dt``.
    dt: float = CONTROL_DT
    #: Largest dt of one predict step, s (after missed ticks; longer gaps are capped).
    max_dt: float = 0.02
    #: ``"fast"``: the same equations evaluated in place with precomputed structure
    #: (state kept in the ``filterpy.kalman.KalmanFilter`` object's ``x``/``P``);
    #: ``"filterpy"``: ``KalmanFilter.predict`` / ``update`` (Joseph form).  Both give
    #: the same result to round-off (tested); ``fast`` is ~3x cheaper.
    backend: Literal["fast", "filterpy"] = "fast"
    #: Process noise of the base position, m^2/s (Q block = value * dt) [CHEETAH].
    process_noise_position: float = 1.0e-3
    #: Process noise of the base velocity (IMU acceleration noise), (m/s)^2/s [CHEETAH].
    process_noise_velocity: float = 9.8e-3
    #: Process noise of a stance foot's world position (slip), m^2/s [CHEETAH].
    process_noise_foot: float = 2.0e-3
    #: Noise of the kinematic foot position relative to the base (world axes), m^2 [CHEETAH].
    measurement_noise_foot_position: float = 1.0e-3
    #: Noise of the base velocity measured through one stance foot, (m/s)^2 [CHEETAH].
    measurement_noise_foot_velocity: float = 0.1
    #: Noise of a stance foot's height measurement (foot centre at ground + radius), m^2 [CHEETAH].
    measurement_noise_foot_height: float = 1.0e-3
    #: Variance multiplier for a foot with contact probability p: ``1 + (1 - p) * factor``,
    #: applied to that foot's process noise, velocity and height measurement noise
    #: (dimensionless; [CHEETAH] uses 100; larger = swing feet are trusted less).
    swing_noise_factor: float = 1000.0
    #: Also blend a foot's velocity/height measurement towards the prediction by its
    #: contact probability p (``z = p z_meas + (1 - p) z_pred``), as [CHEETAH] does.
    blend_swing_measurements: bool = True
    #: Initial variance of the base position, m^2 (the first LowState initialises the state).
    initial_position_variance: float = 1.0e-4
    #: Initial variance of the base velocity, (m/s)^2 (initial velocity 0).
    initial_velocity_variance: float = 1.0e-2
    #: Initial variance of each foot position, m^2.
    initial_foot_variance: float = 1.0e-4
    #: Initial base x, y in the world (odom) frame, m (z comes from the leg kinematics).
    initial_xy: tuple[float, float] = (0.0, 0.0)
    #: World z of the (flat) ground under the feet, m.
    ground_height: float = 0.0
    #: Foot sphere radius, m: a stance foot centre is measured at ground_height + radius [GO2].
    foot_radius: float = FOOT_RADIUS
    #: Model the feet as spheres rolling on the ground: a stance foot's centre moves at
    #: ``omega_calf_world x (foot_radius z)`` (not zero), in the velocity measurement and
    #: the foot prediction.  False: point feet (the [CHEETAH] model).
    rolling_feet: bool = True

    def __post_init__(self) -> None:
        _positive("kalman.dt", self.dt)
        _positive("kalman.max_dt", self.max_dt)
        for name in (
            "process_noise_position",
            "process_noise_velocity",
            "process_noise_foot",
            "measurement_noise_foot_position",
            "measurement_noise_foot_velocity",
            "measurement_noise_foot_height",
            "initial_position_variance",
            "initial_velocity_variance",
            "initial_foot_variance",
        ):
            _positive(f"kalman.{name}", getattr(self, name))
        _non_negative("kalman.swing_noise_factor", self.swing_noise_factor)
        _non_negative("kalman.foot_radius", self.foot_radius)
        if self.backend not in ("fast", "filterpy"):
            raise ValueError(f"kalman.backend must be 'fast' or 'filterpy', got {self.backend!r}")


@dataclasses.dataclass
class ContactConfig:
    """Contact probability per foot: MPC contact schedule blended with the foot force."""

    #: Foot force at or below which the force says "no contact" (probability 0), N.
    force_low_N: float = 5.0
    #: Foot force at or above which the force says "contact" (probability 1), N; linear between.
    force_high_N: float = 30.0
    #: Weight of the schedule in the blend ``w * p_schedule + (1 - w) * p_force`` when both
    #: are available (dimensionless, 0..1); with only one source, that source is used alone.
    schedule_weight: float = 0.5
    #: Fraction of the scheduled stance phase, at its start and at its end, over which the
    #: schedule's trust ramps linearly 0 -> 1 -> 0 (0 disables the ramp) [CHEETAH 0.3].
    trust_window: float = 0.2
    #: Scheduled stance duration, s, to turn the MPC's ``phase_time_left`` into a stance
    #: phase fraction [DESIGN: 0.4 s cycle, 0.5 duty].
    stance_duration_s: float = 0.2
    #: Use the MPC contact schedule (when a fresh MPC output is available).
    use_schedule: bool = True
    #: Use the LowState foot forces.
    use_foot_force: bool = True
    #: Probability used when neither source is available (e.g. before the MPC starts and
    #: with foot forces disabled), 0..1.
    fallback_probability: float = 1.0

    def __post_init__(self) -> None:
        if not self.force_high_N > self.force_low_N:
            raise ValueError(
                f"contact.force_high_N ({self.force_high_N}) must exceed force_low_N ({self.force_low_N})"
            )
        for name in ("schedule_weight", "fallback_probability"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"contact.{name} must be in [0, 1], got {value!r}")
        if not 0.0 <= self.trust_window <= 0.5:
            raise ValueError(f"contact.trust_window must be in [0, 0.5], got {self.trust_window!r}")
        _positive("contact.stance_duration_s", self.stance_duration_s)


#: LLC gains ``ros2 param set`` may change while the node runs, with the range ROS enforces
#: (N m/rad, N m s/rad): up to about twice the stand-up gains (``SafetyConfig.stand_kp``
#: 50, ``stand_kd`` 3); the policies were trained at kp 28, kd 1.
LIVE_GAIN_RANGES = {"llc.kp": (0.0, 60.0), "llc.kd": (0.0, 5.0)}


@dataclasses.dataclass
class LLCConfig:
    """Low-level controller: ``q = a, dq = 0, kp, kd, tau = tau_ff`` per motor."""

    #: ``ours`` (policy a, MPC tau_ff), ``baseline`` / ``baseline_dr`` (policy a,
    #: tau_ff = 0), ``mpc_pd`` (a = MPC q_ref, MPC tau_ff, no policy).
    controller: ControllerVariant = "ours"
    #: Position gain sent to every motor, N m/rad [GO2 LLC_KP, paper Kp = 28].
    kp: float = LLC_KP
    #: Velocity gain sent to every motor, N m s/rad [GO2 LLC_KD, paper Kd = 1].
    kd: float = LLC_KD
    #: ``mpc_pd`` only: send ``dq = `` the MPC's ``dq_ref`` (the joint PD tracks the MPC's
    #: joint trajectory, as in the classic MPC controller) instead of ``dq = 0`` (the
    #: paper's LLC of the policy variants, where ``Kd`` damps every planned motion).
    mpc_pd_velocity_reference: bool = True
    #: ``mpc_pd`` with ``mpc_pd_velocity_reference`` only: add ``D dq_ref`` to ``tau``, the
    #: torque the joints' viscous damping ``D`` takes along the MPC's planned joint
    #: motion, N m s/rad [GO2 JOINT_DAMPING, the model's joint damping; 0 disables].  It
    #: must be the damping of the robot driven: bringup --robot go2 sets ROBOT_JOINT_DAMPING.
    #: Uncompensated, it brakes every swing (20 N m at 10 rad/s against the Kp = 28
    #: PD: the swing foot lags its reference by ~D / Kp = 70 ms, lands late and hard)
    #: and every stance sweep.
    mpc_pd_damping_compensation: float = JOINT_DAMPING
    #: ``ours`` only: the same velocity reference as ``mpc_pd`` (``dq = dq_ref``, ``tau +=
    #: D dq_ref``), so that the MPC's feed-forward carries the damping of the planned joint
    #: motion and the policy's PD need not lead its target to overcome it.  Beyond the
    #: paper's LLC: only for a policy trained with it (its metadata's
    #: ``velocity_feedforward``; bringup sets this from the policy file).
    ours_velocity_reference: bool = False
    #: Clip q to the joint limits and tau to the torque limits (``go2_common.constants``)
    #: so that the bridge never rejects a command; in-range values pass unchanged.
    clip_to_limits: bool = True

    def __post_init__(self) -> None:
        if self.controller not in CONTROLLER_VARIANTS:
            raise ValueError(f"llc.controller must be one of {CONTROLLER_VARIANTS}, got {self.controller!r}")
        _non_negative("llc.kp", self.kp)
        _non_negative("llc.kd", self.kd)
        _non_negative("llc.mpc_pd_damping_compensation", self.mpc_pd_damping_compensation)


@dataclasses.dataclass
class SafetyConfig:
    """Safety state machine: PASSIVE -> STAND_UP -> HOLD -> LOCOMOTION, DAMPING on faults."""

    #: Velocity gain in PASSIVE and DAMPING (kp = 0, tau = 0), N m s/rad.
    damping_kd: float = 2.0
    #: Position gain during STAND_UP and HOLD, N m/rad.
    stand_kp: float = 50.0
    #: Velocity gain during STAND_UP and HOLD, N m s/rad.
    stand_kd: float = 3.0
    #: Duration of the stand-up interpolation (smoothstep from the measured joint
    #: positions at entry to ``constants.DEFAULT_JOINT_POSITIONS``), s.
    stand_up_duration_s: float = 1.8
    #: Leave PASSIVE by itself (after ``passive_duration_s``) instead of waiting for
    #: ``request_stand_up()``.
    auto_stand_up: bool = True
    #: Minimum time in PASSIVE before the automatic stand-up, s.
    passive_duration_s: float = 0.2
    #: Leave HOLD for LOCOMOTION by itself (after ``hold_duration_s``, once the inputs
    #: the controller needs are fresh) instead of waiting for ``request_locomotion()``.
    auto_locomotion: bool = True
    #: Minimum time in HOLD (standing at the default pose) before locomotion, s
    #: (0: go on as soon as the inputs are fresh).
    hold_duration_s: float = 0.5
    #: Largest age of the MPC output, ticks (LowState tick - MpcOutput tick), in
    #: LOCOMOTION; older -> DAMPING.  10 ticks = 20 ms.
    max_mpc_age_ticks: int = 10
    #: Age of the policy action, ticks, beyond which the LLC stops using it in LOCOMOTION
    #: (not used by ``mpc_pd``): the policy runs every 10 ticks, so 25 ticks = 50 ms allows
    #: one late action.  An older action is replaced by the MPC's reference joint positions
    #: (``a = q_ref``: ``mpc_pd``'s law, which walks on its own) until a fresh one comes, for
    #: at most ``max_policy_age_ticks``; without a fresh MPC output to fall back on -> DAMPING.
    policy_fallback_age_ticks: int = 25
    #: Largest age of the policy action, ticks, in LOCOMOTION; older -> DAMPING (a policy
    #: that has stopped).  250 ticks = 0.5 s; equal to ``policy_fallback_age_ticks``: no
    #: fallback, the stale action damps at once.
    max_policy_age_ticks: int = 250
    #: The ``baseline`` variants need a fresh MPC output too (the policy's observation
    #: holds the MPC reference); False: only the policy action is checked.
    mpc_required_for_baseline: bool = True
    #: Largest time since the last accepted LowState when ``tick(t)`` runs, s; older ->
    #: DAMPING (outside PASSIVE).
    max_lowstate_age_s: float = 0.02
    #: A measured joint velocity above this (rad/s) is a fault: damping (the Go2's motors
    #: are rated to ~30 rad/s, go2_common.constants.JOINT_VELOCITY_LIMIT).
    max_joint_velocity: float = JOINT_VELOCITY_LIMIT
    #: Fall when the projected gravity's body z exceeds this (upright: -1; tilt angle
    #: theta gives -cos theta; -0.5 = 60 deg), dimensionless.  Checked outside PASSIVE.
    fall_projected_gravity_z: float = -0.5
    #: Fall when the estimated base height above the stance feet is below this, m
    #: (checked in HOLD and LOCOMOTION; the Go2 stands at 0.333 m in the default pose,
    #: its lying pose puts the base 0.115 m above the feet).
    fall_min_base_height_m: float = 0.15
    #: A non-finite or wrongly sized input (or a diverged estimate) sends STAND_UP, HOLD
    #: and LOCOMOTION to DAMPING (it is always rejected and counted).
    damp_on_invalid_input: bool = True
    #: An out-of-order or duplicate tick also sends them to DAMPING (otherwise it is
    #: only rejected and counted; staleness catches a source that stops).
    damp_on_out_of_order: bool = False
    #: Accepted deviation of the IMU quaternion norm from 1 (dimensionless).
    quaternion_norm_tolerance: float = 0.1
    #: Number of transitions kept in ``SafetyStateMachine.transitions``.
    transition_log_size: int = 1000

    def __post_init__(self) -> None:
        for name in ("damping_kd", "stand_kp", "stand_kd", "passive_duration_s", "hold_duration_s"):
            _non_negative(f"safety.{name}", getattr(self, name))
        for name in ("stand_up_duration_s", "max_lowstate_age_s", "quaternion_norm_tolerance", "max_joint_velocity"):
            _positive(f"safety.{name}", getattr(self, name))
        for name in ("max_mpc_age_ticks", "max_policy_age_ticks", "policy_fallback_age_ticks"):
            if getattr(self, name) < 0:
                raise ValueError(f"safety.{name} must be >= 0, got {getattr(self, name)!r}")
        if self.policy_fallback_age_ticks > self.max_policy_age_ticks:
            raise ValueError(f"safety.policy_fallback_age_ticks ({self.policy_fallback_age_ticks}) must be "
                             f"<= safety.max_policy_age_ticks ({self.max_policy_age_ticks})")
        if self.transition_log_size < 1:
            raise ValueError("safety.transition_log_size must be >= 1")


@dataclasses.dataclass
class StateEstimatorConfig:
    """Configuration of the whole node core (``ros__parameters`` of ``state_estimator``)."""

    kalman: KalmanConfig = dataclasses.field(default_factory=KalmanConfig)
    contact: ContactConfig = dataclasses.field(default_factory=ContactConfig)
    llc: LLCConfig = dataclasses.field(default_factory=LLCConfig)
    safety: SafetyConfig = dataclasses.field(default_factory=SafetyConfig)


def load_state_estimator_config(path: str | Path, node_name: str | None = None) -> StateEstimatorConfig:
    """Load ``StateEstimatorConfig`` from the ``ros__parameters`` of a node YAML file."""
    return load_config(StateEstimatorConfig, path, node_name)


@dataclasses.dataclass
class RobotInterfaceConfig:
    """Which low-level interface /lowstate and /lowcmd speak (see node.py)."""

    #: ``"go2"``: go2_msgs/LowState and LowCmd (header stamp and tick: the simulation's
    #: interface, lockstep or realtime).  ``"unitree"``: the Go2's own unitree_go messages
    #: (rt/lowstate, rt/lowcmd; go2_common.unitree_interface): realtime only, stamps from
    #: this machine's clock, ticks from the arrival times, CRC on every LowCmd.
    interface: Literal["go2", "unitree"] = "go2"
    #: unitree: with no LowState for this long (wall clock), s, the node sends damping
    #: commands on its own, every this long, until LowStates come again.
    lowstate_watchdog_s: float = 0.02
    #: unitree: check the CRC of each LowState whose crc field is filled in (a mismatch is
    #: rejected and counted in ``lowstate_crc_rejects``).
    check_lowstate_crc: bool = True

    def __post_init__(self) -> None:
        _positive("lowstate_watchdog_s", self.lowstate_watchdog_s)


@dataclasses.dataclass
class TimingConfig:
    """How the node lines up its inputs in time (see state_estimator_node/node.py)."""

    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: The LLC at tick k uses the MPC output of tick k - this: the MPC solves in parallel
    #: with the bridge and the LLC.  2 ticks (4 ms) let the MPC's ~1 ms cycle overlap the
    #: rest of the pipeline (real-time factor 0.53 -> 0.68 measured, tracking unchanged);
    #: on a real robot the MPC thread's output is similarly a few ms old.
    mpc_latency_ticks: int = 2
    #: ... and the policy action of the last policy tick <= k - this.
    policy_latency_ticks: int = 1
    #: Policy period in ticks (50 Hz at 500 Hz ticks).
    policy_period_ticks: int = 10
    #: Lockstep: wall time to wait for a tick's due inputs before going on without them, s.
    input_timeout_s: float = 2.0
    #: Lockstep, tick 0 only: how long to wait for the first answers of the MPC and the
    #: policy, s.  The stack starts at tick 0 once every node answered it (the bridge
    #: republishes tick 0 meanwhile); a node that is still loading (TorchScript,
    #: pinocchio; 10+ s on a loaded 2-core machine) must not make the run start
    #: without it, which would then stall tick by tick on ``input_timeout_s``.
    first_tick_timeout_s: float = 60.0
    #: Publish /odom every this many ticks (10 = 50 Hz; /state_estimate is every tick).
    odom_every_ticks: int = 10
    #: Relay the policy's inputs at its rate (go2_common.names.POLICY_INPUT_*): the LowState
    #: of each policy tick k and the MPC outputs of ticks k - policy_mpc_latency_ticks and
    #: the one before (and of tick 0, for the start).  The policy then takes 3 messages per
    #: period instead of 20 at 500 Hz: ~2.5 -> ~1 ms of its CPU per action, so that its
    #: action is not late (docs/performance.md).  Only with a policy controller.
    relay_policy_inputs: bool = True
    #: The policy's ``PolicyNodeConfig.mpc_latency_ticks`` (the same default; a test checks it).
    policy_mpc_latency_ticks: int = 1

    def __post_init__(self) -> None:
        if self.mpc_latency_ticks < 1 or self.policy_latency_ticks < 1:
            raise ValueError("latencies must be >= 1 tick (the inputs are computed in parallel)")
        if self.odom_every_ticks < 1:
            raise ValueError("odom_every_ticks must be >= 1")
        if self.policy_mpc_latency_ticks < 1:
            raise ValueError("policy_mpc_latency_ticks must be >= 1")
        if self.policy_period_ticks < 1 or not self.input_timeout_s > 0:
            raise ValueError("policy_period_ticks must be >= 1 and input_timeout_s > 0")
        if not self.first_tick_timeout_s > 0:
            raise ValueError("first_tick_timeout_s must be > 0")
