"""``StateEstimator``: IMU orientation + leg kinematics + linear Kalman filter.

Per LowState tick:

1. orientation and angular velocity straight from the IMU: ``R`` (world <- base)
   from the quaternion (w, x, y, z), roll/pitch/yaw, gyroscope (body frame) and
   ``R @ gyro`` (world frame);
2. foot positions and velocities relative to the base (base frame) from the
   joint positions/velocities (``go2_common.leg_kinematics``), and, with
   ``kalman.rolling_feet``, the world velocity of each foot-sphere centre
   if it rolls on the ground, ``u = omega_foot x (r z_world)`` (``omega_foot``
   = the calf's world angular velocity, ``r`` = foot radius): a stance foot's
   centre is not fixed when the calf turns -- it rolls forward by ``r`` times
   the calf's pitch change (~1 cm per 0.2 s stance of the Go2 trot, a 0.05 m/s
   under-estimate of the forward velocity if ignored);
3. contact probability per foot (``contact.contact_probability``) from the MPC
   schedule (if given) and the foot forces;
4. one predict + update of the 18-state filter (``kalman.PositionVelocityKF``).

The first tick initialises the filter instead: base at ``(initial_xy, h)`` with
``h`` such that the (contact-weighted) feet are at ``ground_height + foot_radius``,
zero velocity, feet at their kinematic world positions.

Inputs are expected to be validated (``SafetyStateMachine`` does it in
``ControlCore``); a non-finite state or a failed filter update re-initialises the
filter at the next tick (``diverged`` tells the caller).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from go2_common import leg_kernel
from go2_common.constants import NUM_LEGS
from go2_common.leg_kinematics import calf_angular_velocities_base, foot_positions_base, foot_velocities_base
from go2_common.rotations import rotation_and_unit_quaternion, rotation_matrix_to_rpy, skew
from go2_common.types import EstimatedStateData, LowStateData

from state_estimator_node.config import ContactConfig, KalmanConfig
from state_estimator_node.contact import contact_probability, stance_phase_from_time_left
from state_estimator_node.kalman import GRAVITY_WORLD, PositionVelocityKF


@dataclasses.dataclass
class EstimatorOutput(EstimatedStateData):
    """``go2_common.types.EstimatedStateData`` plus what the safety checks use."""

    #: (3,) unit gravity direction in the body frame (upright: 0, 0, -1).
    projected_gravity: np.ndarray
    #: Base height above the ground points of the stance feet (contact-weighted), from this
    #: tick's leg kinematics, m; with no foot in contact: position z - ground height.
    base_height: float

    @property
    def time(self) -> float:
        """Alias of ``stamp`` (sim time, s)."""
        return self.stamp


def foot_kinematics_base(q, dq) -> tuple[np.ndarray, np.ndarray]:
    """Foot centres (4, 3) and their velocities (4, 3) relative to the base, base frame.

    ``go2_common.leg_kinematics``' ``foot_positions_base`` and ``foot_velocities_base =
    J(q) dq``, compiled where numba is there (``go2_common.leg_kernel``, the same numbers
    to 1e-13); q, dq (12,) in motor order.
    """
    if leg_kernel.AVAILABLE:
        return leg_kernel.feet_and_velocities(q, dq)
    return foot_positions_base(q), foot_velocities_base(q, dq)


class StateEstimator:
    """Base pose/velocity and foot positions from one LowState per tick."""

    def __init__(self, kalman: KalmanConfig | None = None, contact: ContactConfig | None = None):
        self.kalman_config = kalman if kalman is not None else KalmanConfig()
        self.contact_config = contact if contact is not None else ContactConfig()
        self.filter = PositionVelocityKF(self.kalman_config)
        if leg_kernel.AVAILABLE:
            leg_kernel.warm_up()  # compiled now, not in the first tick
        self._last_tick: int | None = None
        self._needs_reset = False
        #: True once the last result was non-finite (the filter re-initialises next tick).
        self.diverged = False
        #: Number of re-initialisations after a non-finite result.
        self.divergence_count = 0
        self.last_estimate: EstimatorOutput | None = None

    @property
    def initialized(self) -> bool:
        return self._last_tick is not None

    def reset(self) -> None:
        """Forget the state; the next tick initialises the filter again."""
        self._last_tick = None
        self._needs_reset = False
        self.diverged = False
        self.last_estimate = None

    # ------------------------------------------------------------------ API
    def update(self, lowstate: LowStateData, scheduled_contact=None, phase_time_left=None) -> EstimatorOutput:
        """One tick from a (validated) LowState.

        Args:
            lowstate: the measurement.
            scheduled_contact: (4,) MPC reference contact or None (no fresh MPC output).
            phase_time_left: (4,) MPC ``phase_time_left``, s, or None.
        """
        p_rel, v_rel = foot_kinematics_base(lowstate.q, lowstate.dq)
        stance_phase = None
        if scheduled_contact is not None and phase_time_left is not None:
            stance_phase = stance_phase_from_time_left(
                scheduled_contact, phase_time_left, self.contact_config.stance_duration_s
            )
        contact = contact_probability(scheduled_contact, lowstate.foot_force, stance_phase, self.contact_config)
        w_feet = calf_angular_velocities_base(lowstate.q, lowstate.dq) if self.kalman_config.rolling_feet else None
        return self.update_from_kinematics(
            lowstate.tick,
            lowstate.stamp,
            lowstate.quaternion,
            lowstate.gyroscope,
            lowstate.accelerometer,
            p_rel,
            v_rel,
            contact,
            w_feet,
            joint_positions=lowstate.q,
        )

    def update_from_kinematics(
        self,
        tick: int,
        stamp: float,
        quaternion,
        gyroscope,
        accelerometer,
        foot_positions_base_: np.ndarray,
        foot_velocities_base_: np.ndarray,
        contact: np.ndarray,
        foot_angular_velocities_base_: np.ndarray | None = None,
        joint_positions: np.ndarray | None = None,
    ) -> EstimatorOutput:
        """One tick from IMU data and foot kinematics relative to the base (base frame).

        Args:
            tick, stamp: LowState tick and sim time, s.
            quaternion: (4,) IMU orientation w, x, y, z.
            gyroscope: (3,) body angular velocity, rad/s.
            accelerometer: (3,) body specific force, m/s^2.
            foot_positions_base_: (4, 3) foot centres relative to the base, base frame, m.
            foot_velocities_base_: (4, 3) their velocities relative to the base, base frame, m/s.
            contact: (4,) contact probability.
            foot_angular_velocities_base_: (4, 3) angular velocity of each foot (its calf)
                relative to the base, base frame, rad/s, or None: point feet (the foot
                centre of a stance foot is fixed).  Given, each foot centre is taken to
                roll on the (flat) ground: world velocity ``u = omega_f x (r z)`` with
                ``omega_f = R (gyro + omega_rel)``, ``r = kalman.foot_radius``; ``u`` is
                added to the velocity measurement and moves the foot in the prediction
                (exact for a stance foot; a swing foot's state follows its kinematics
                anyway, through its inflated process noise).
            joint_positions: (12,) measured motor q, rad, passed through to the estimate
                (``EstimatedStateData.joint_positions``, which the CCMPC reads); NaN when
                not given.
        """
        cfg = self.kalman_config
        rot, quat = rotation_and_unit_quaternion(quaternion)
        omega = np.asarray(gyroscope, dtype=float).reshape(3)
        p_rel = np.asarray(foot_positions_base_, dtype=float).reshape(NUM_LEGS, 3)
        v_rel = np.asarray(foot_velocities_base_, dtype=float).reshape(NUM_LEGS, 3)
        contact_list = [min(max(c, 0.0), 1.0) for c in np.asarray(contact, dtype=float).reshape(NUM_LEGS).tolist()]
        contact = np.array(contact_list)
        # Foot relative positions in world axes: rows of p_rel @ R^T.
        p_rel_world = p_rel @ rot.T
        updated = True
        if self._last_tick is None or self._needs_reset:
            if self._needs_reset:
                self.divergence_count += 1
            self._initialize(p_rel_world, contact)
        else:
            dt = min(max(tick - self._last_tick, 0) * cfg.dt, cfg.max_dt)
            accel_world = rot @ np.asarray(accelerometer, dtype=float).reshape(3) + GRAVITY_WORLD
            # Base velocity seen through each foot: -R (v_rel + omega x p_rel) (+ u, rolling).
            v_meas = -(v_rel + p_rel @ skew(omega).T) @ rot.T
            u_foot = None
            if foot_angular_velocities_base_ is not None:
                # World x, y of omega_f = R (omega + omega_rel), per foot: (4, 2).
                w_xy = (np.asarray(foot_angular_velocities_base_, dtype=float).reshape(NUM_LEGS, 3) + omega) @ rot[:2].T
                # omega_f x (0, 0, r) = r (omega_fy, -omega_fx, 0)
                roll = np.zeros((NUM_LEGS, 3))
                roll[:, 0] = w_xy[:, 1]
                roll[:, 1] = w_xy[:, 0]
                roll[:, 0:2] *= (cfg.foot_radius, -cfg.foot_radius)
                v_meas += roll
                u_foot = roll
            updated = self.filter.step(dt, accel_world, p_rel_world, v_meas, contact, clip=False,
                                       foot_velocity_world=u_foot)
        self._last_tick = int(tick)
        q = np.full(12, np.nan) if joint_positions is None else np.array(joint_positions, dtype=float).reshape(12)
        est = self._output(tick, stamp, rot, quat, omega, contact, contact_list, p_rel_world, q)
        # A skipped update (non-finite covariance) or a non-finite state: re-initialise next tick.
        finite = updated and bool(np.isfinite(self.filter.x).all())
        self.diverged = not finite
        self._needs_reset = not finite
        self.last_estimate = est
        return est

    # ------------------------------------------------------------------ internals
    def _initialize(self, p_rel_world: np.ndarray, contact: np.ndarray) -> None:
        cfg = self.kalman_config
        w = contact if contact.sum() > 1e-6 else np.ones(NUM_LEGS)
        mean_foot_z = float(w @ p_rel_world[:, 2]) / float(w.sum())
        base = np.array([cfg.initial_xy[0], cfg.initial_xy[1], cfg.ground_height + cfg.foot_radius - mean_foot_z])
        self.filter.reset(base, np.zeros(3), base + p_rel_world)
        self._needs_reset = False

    def _output(self, tick, stamp, rot, quat, omega, contact, contact_list, p_rel_world, q) -> EstimatorOutput:
        cfg = self.kalman_config
        x = self.filter.x.copy()
        pos = x[0:3]
        vel = x[3:6]
        feet = x[6:18].reshape(NUM_LEGS, 3)
        # Height of the base above its stance feet' ground points, straight from this tick's
        # kinematics (no filter lag; independent of the world z of the terrain).
        wsum = sum(contact_list)
        if wsum > 0.5:
            zs = p_rel_world[:, 2].tolist()
            height = cfg.foot_radius - sum(c * z for c, z in zip(contact_list, zs)) / wsum
        else:
            height = float(x[2]) - cfg.ground_height
        return EstimatorOutput(
            tick=int(tick),
            stamp=float(stamp),
            position=pos,
            quaternion=quat,
            rpy=rotation_matrix_to_rpy(rot),
            linear_velocity_world=vel,
            linear_velocity_body=rot.T @ vel,
            angular_velocity_body=np.array(omega),
            angular_velocity_world=rot @ omega,
            foot_positions_world=feet,
            contact_probability=contact,
            covariance_diagonal=np.diagonal(self.filter.P).copy(),
            joint_positions=q,
            projected_gravity=-rot[2, :],
            base_height=height,
        )
