"""The 18-state linear Kalman filter of the MIT Mini Cheetah (Bledt et al. 2018).

State (world frame ``odom``)::

    x = [p_base (3), v_base (3), p_foot_FR (3), p_foot_FL (3), p_foot_RR (3), p_foot_RL (3)]

Process (``dt`` = time since the previous tick)::

    p_base += v_base dt
    v_base += a_world dt,        a_world = R a_imu + g   (g = (0, 0, -9.81))
    p_foot += u_foot dt          (u_foot: the known world velocity of a stance foot's
                                  centre, e.g. a rolling sphere's ``omega x r n``;
                                  0 if not given; swing feet get large process
                                  noise so they follow the kinematics)

i.e. ``x' = F x + B a_world + dt [0; 0; u_foot]`` with ``F = I + dt [0 I 0; 0 0 0;
0 0 0]`` and ``B = dt [0; I; 0]``.  Measurements (28), per foot ``i``::

    rows 3i..3i+2        p_foot_i - p_base = R p_rel_i                        (12)
    rows 12+3i..12+3i+2  v_base = -R (v_rel_i + omega x p_rel_i) + u_foot_i   (12)
    row  24+i            p_foot_i,z = ground_height + foot_radius             (4)

with ``p_rel_i`` / ``v_rel_i`` the foot position / velocity relative to the base
from the leg kinematics (base frame), ``omega`` the gyroscope (body frame) and
``R`` world <- base.  The velocity rows hold because a stance foot centre moves
at ``u_foot`` in the world (zero for a point foot; the caller adds ``u_foot`` to
its velocity measurement); the height rows because a stance foot rests on the
ground.  A foot
with contact probability ``p`` gets its process noise, velocity noise and
height noise multiplied by ``1 + (1 - p) * swing_noise_factor`` and, if
``blend_swing_measurements``, its velocity/height measurement blended towards the
prediction, ``z = p z_meas + (1 - p) H x_prior`` (the MIT Cheetah "trust").

Noise: ``Q = diag(q_p, q_p, q_p, q_v, q_v, q_v, q_f...) * dt`` (variance rates from
``KalmanConfig``), ``R = diag(r_p x 12, r_v x 12, r_h x 4)`` before the inflation.

The filter is a ``filterpy.kalman.KalmanFilter`` (``self.kf``: ``x`` (18, 1), ``P``,
``F``, ``B``, ``H``, ``Q``, ``R`` hold the current model).  Two backends evaluate the
same equations:

* ``filterpy``: ``kf.predict(u)`` and ``kf.update(z)`` (general dense code,
  Joseph-form covariance update, an explicit 28 x 28 inverse);
* ``fast`` (default): the same predict and update done in place on ``kf.x`` /
  ``kf.P`` with fewer, cheaper numpy calls: the four velocity measurements, which
  share their ``H`` rows (``v_base``) and have independent noise, are fused into
  their precision-weighted mean with variance ``1 / sum(1 / r_i)`` -- an exact
  reduction that leaves the posterior unchanged -- so the update has 19 rows,
  not 28; the innovation covariance is factored by Cholesky (LAPACK
  ``dpotrf``/``dpotrs``) instead of inverted; ``P = P - K H P`` is symmetrised
  (equal to the Joseph form for the optimal gain).  In this mode ``kf.Q`` and
  ``kf.R`` are not rebuilt per step (``q_diag`` holds the process-noise
  diagonal of the last step; ``r_diag`` is only kept by the filterpy backend).

Neither backend raises on a numerically failed update (non-positive-definite
innovation covariance): the update is skipped and counted in
``failed_updates``.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.kalman import KalmanFilter
from scipy.linalg import lapack

from go2_common.constants import GRAVITY, NUM_LEGS

from state_estimator_node.config import KalmanConfig

#: State and measurement sizes.
N_STATE = 18
N_MEAS = 28
#: State slices.
POS = slice(0, 3)
VEL = slice(3, 6)
FEET = slice(6, 18)
#: Indices of the foot z coordinates in the state.
FOOT_Z = np.array([6 + 3 * i + 2 for i in range(NUM_LEGS)])
#: Gravity in the world frame, m/s^2.
GRAVITY_WORLD = np.array([0.0, 0.0, -GRAVITY])


def measurement_matrix() -> np.ndarray:
    """The constant (28, 18) measurement matrix ``H`` (see the module docstring)."""
    h = np.zeros((N_MEAS, N_STATE))
    eye = np.eye(3)
    for i in range(NUM_LEGS):
        h[3 * i : 3 * i + 3, POS] = -eye
        h[3 * i : 3 * i + 3, 6 + 3 * i : 9 + 3 * i] = eye
        h[12 + 3 * i : 15 + 3 * i, VEL] = eye
        h[24 + i, 6 + 3 * i + 2] = 1.0
    return h


def transition_matrix(dt: float) -> np.ndarray:
    """``F`` (18, 18) for a step of ``dt`` seconds."""
    f = np.eye(N_STATE)
    f[POS, VEL] = dt * np.eye(3)
    return f


def input_matrix(dt: float) -> np.ndarray:
    """``B`` (18, 3) mapping the world acceleration (gravity included) to the state."""
    b = np.zeros((N_STATE, 3))
    b[VEL, :] = dt * np.eye(3)
    return b


class PositionVelocityKF:
    """Linear KF over base position/velocity and four world foot positions."""

    def __init__(self, config: KalmanConfig | None = None):
        self.config = config if config is not None else KalmanConfig()
        cfg = self.config
        self.kf = KalmanFilter(dim_x=N_STATE, dim_z=N_MEAS, dim_u=3)
        self._H = measurement_matrix()
        self._Ht = np.ascontiguousarray(self._H.T)
        self.kf.H = self._H
        self.kf.F = transition_matrix(cfg.dt)
        self.kf.B = input_matrix(cfg.dt)
        self._dt_in_F = cfg.dt
        # Base (un-inflated) diagonals: process variance rates and measurement variances.
        self._q_rate = np.concatenate(
            [
                np.full(3, cfg.process_noise_position),
                np.full(3, cfg.process_noise_velocity),
                np.full(3 * NUM_LEGS, cfg.process_noise_foot),
            ]
        )
        self._r_base = np.concatenate(
            [
                np.full(3 * NUM_LEGS, cfg.measurement_noise_foot_position),
                np.full(3 * NUM_LEGS, cfg.measurement_noise_foot_velocity),
                np.full(NUM_LEGS, cfg.measurement_noise_foot_height),
            ]
        )
        #: Q diagonal of the last step (both backends) and R diagonal (28) of the last step
        #: (filterpy backend only; the fast backend builds its reduced 19-row R in place).
        self.q_diag = self._q_rate * cfg.dt
        self.r_diag = self._r_base.copy()
        self.kf.Q = np.diag(self.q_diag)
        self.kf.R = np.diag(self.r_diag)
        self._stance_foot_z = cfg.ground_height + cfg.foot_radius
        # Work buffers of the fast backend.
        self._z = np.zeros(N_MEAS)
        self._tmp = np.zeros((N_STATE, N_STATE))
        # Reduced (19-row) measurement model of the fast backend: 12 foot positions, the
        # fused base velocity (3), 4 foot heights.
        self._H19 = np.concatenate([self._H[0:12], self._H[12:15], self._H[24:28]])
        self._Ht19 = np.ascontiguousarray(self._H19.T)
        self._z19 = np.zeros(19)
        self._PHt19 = np.zeros((N_STATE, 19))
        self._S19 = np.zeros((19, 19))
        self._S19_diag = self._S19.reshape(-1)[::20]
        self._r_pos_list = [cfg.measurement_noise_foot_position] * 12
        self._dt_fast = None
        self._q_dt = None
        #: Number of updates skipped because the innovation covariance was not positive definite.
        self.failed_updates = 0
        self.reset(np.zeros(3), np.zeros(3), np.zeros((NUM_LEGS, 3)))

    # ------------------------------------------------------------------ state
    def reset(self, base_position, base_velocity, foot_positions, covariance_diagonal=None) -> None:
        """Set the state and a diagonal covariance (config initial variances by default)."""
        cfg = self.config
        x = np.empty((N_STATE, 1))
        x[POS, 0] = np.asarray(base_position, dtype=float).reshape(3)
        x[VEL, 0] = np.asarray(base_velocity, dtype=float).reshape(3)
        x[FEET, 0] = np.asarray(foot_positions, dtype=float).reshape(3 * NUM_LEGS)
        if covariance_diagonal is None:
            covariance_diagonal = np.concatenate(
                [
                    np.full(3, cfg.initial_position_variance),
                    np.full(3, cfg.initial_velocity_variance),
                    np.full(3 * NUM_LEGS, cfg.initial_foot_variance),
                ]
            )
        self.kf.x = x
        self.kf.P = np.diag(np.asarray(covariance_diagonal, dtype=float).reshape(N_STATE))
        self._bind()

    def _bind(self) -> None:
        # Views into the filterpy arrays for the in-place fast backend.
        self._x = self.kf.x[:, 0]
        self._P = self.kf.P
        self._P_diag = self._P.reshape(-1)[:: N_STATE + 1]

    @property
    def x(self) -> np.ndarray:
        """State (18,), a view of ``kf.x`` (copy it to keep it)."""
        return self.kf.x[:, 0]

    @property
    def P(self) -> np.ndarray:
        """Covariance (18, 18), ``kf.P`` itself (copy it to keep it)."""
        return self.kf.P

    # ------------------------------------------------------------------ step
    def _noise_filterpy(self, dt: float, contact: np.ndarray) -> None:
        cfg = self.config
        inflation = 1.0 + (1.0 - contact) * cfg.swing_noise_factor
        infl3 = np.repeat(inflation, 3)
        q = self._q_rate * dt
        q[FEET] *= infl3
        r = self._r_base.copy()
        r[12:24] *= infl3
        r[24:28] *= inflation
        self.q_diag = q
        self.r_diag = r

    def _process_noise_fast(self, dt: float, contact: np.ndarray) -> None:
        f = self.config.swing_noise_factor
        infl = [1.0 + (1.0 - ci) * f for ci in contact.tolist()]
        per_state = [1.0] * 6 + [infl[0]] * 3 + [infl[1]] * 3 + [infl[2]] * 3 + [infl[3]] * 3
        self.q_diag = self._q_rate_dt(dt) * np.array(per_state)

    def _q_rate_dt(self, dt: float) -> np.ndarray:
        if dt != self._q_dt:
            self._q_dt = dt
            self._q_rate_dt_cache = self._q_rate * dt
        return self._q_rate_dt_cache

    def _measurement(self, p_rel_world: np.ndarray, v_base_meas: np.ndarray, contact: np.ndarray) -> np.ndarray:
        z = self._z
        x = self.kf.x[:, 0]  # the prior (after predict)
        z[0:12] = p_rel_world.reshape(12)
        if self.config.blend_swing_measurements:
            c = contact[:, None]
            z[12:24] = (c * v_base_meas + (1.0 - c) * x[VEL]).reshape(12)
            z[24:28] = contact * self._stance_foot_z + (1.0 - contact) * x[FOOT_Z]
        else:
            z[12:24] = v_base_meas.reshape(12)
            z[24:28] = self._stance_foot_z
        return z

    def step(
        self,
        dt: float,
        accel_world: np.ndarray,
        p_rel_world: np.ndarray,
        v_base_meas: np.ndarray,
        contact: np.ndarray,
        clip: bool = True,
        foot_velocity_world: np.ndarray | None = None,
    ) -> bool:
        """One predict + update.

        Args:
            dt: time since the previous step, s.
            accel_world: (3,) base acceleration in the world frame, gravity included
                (``R a_imu + g``), m/s^2.
            p_rel_world: (4, 3) foot position relative to the base, world axes
                (``R p_rel``), m.
            v_base_meas: (4, 3) base velocity measured through each foot,
                ``-R (v_rel + omega x p_rel)``, world, m/s.
            contact: (4,) contact probability per foot, 0..1.
            clip: clip ``contact`` to [0, 1] (False: the caller guarantees it).
            foot_velocity_world: (4, 3) known world velocity of each foot centre
                (``u_foot``: the feet's prediction moves them by ``u_foot dt``), m/s;
                None = 0 (feet fixed).

        Returns:
            True if the update was applied (False: skipped, prediction kept).
        """
        contact = np.asarray(contact, dtype=float).reshape(NUM_LEGS)
        if clip:
            contact = np.minimum(np.maximum(contact, 0.0), 1.0)
        u_foot = None if foot_velocity_world is None else np.asarray(foot_velocity_world, dtype=float).reshape(12)
        if self.config.backend == "filterpy":
            self._noise_filterpy(dt, contact)
            return self._step_filterpy(dt, accel_world, p_rel_world, v_base_meas, contact, u_foot)
        self._process_noise_fast(dt, contact)
        return self._step_fast(dt, np.asarray(accel_world, dtype=float), np.asarray(p_rel_world, dtype=float),
                               np.asarray(v_base_meas, dtype=float), contact, u_foot)

    def _step_filterpy(self, dt, accel_world, p_rel_world, v_base_meas, contact, u_foot=None) -> bool:
        kf = self.kf
        if dt != self._dt_in_F:
            kf.F = transition_matrix(dt)
            kf.B = input_matrix(dt)
            self._dt_in_F = dt
        kf.Q = np.diag(self.q_diag)
        kf.R = np.diag(self.r_diag)
        kf.predict(u=np.asarray(accel_world, dtype=float).reshape(3, 1))
        if u_foot is not None:
            kf.x[FEET, 0] += dt * u_foot
        z = self._measurement(np.asarray(p_rel_world, float), np.asarray(v_base_meas, float), contact)
        x_prior, p_prior = kf.x.copy(), kf.P.copy()
        try:
            kf.update(z.reshape(N_MEAS, 1))
            ok = bool(np.isfinite(kf.P[0, 0]) and np.isfinite(kf.x[0, 0]))
        except np.linalg.LinAlgError:
            ok = False
        if not ok:
            kf.x, kf.P = x_prior, p_prior
            self.failed_updates += 1
        self._bind()
        return ok

    def _step_fast(self, dt, accel_world, p_rel_world, v_base_meas, contact, u_foot=None) -> bool:
        cfg = self.config
        x, P = self._x, self._P
        # --- predict: x = F x + B a (+ u_foot dt);  P = F P F^T + Q
        x[POS] += dt * x[VEL]
        x[VEL] += dt * accel_world
        if u_foot is not None:
            x[FEET] += dt * u_foot
        if dt != self._dt_fast:
            self._F_fast = transition_matrix(dt)
            self._Ft_fast = np.ascontiguousarray(self._F_fast.T)
            self._dt_fast = dt
        np.dot(self._F_fast, P, out=self._tmp)
        np.dot(self._tmp, self._Ft_fast, out=P)
        self._P_diag += self.q_diag
        # --- update with the 4 velocity measurements fused into one (exact: they share
        # H's rows and have independent noise, so their precision-weighted mean with
        # variance 1 / sum(1 / r_i) carries the same information): 19 rows, not 28.
        c = contact.tolist()
        r_v = [cfg.measurement_noise_foot_velocity * (1.0 + (1.0 - ci) * cfg.swing_noise_factor) for ci in c]
        r_h = [cfg.measurement_noise_foot_height * (1.0 + (1.0 - ci) * cfg.swing_noise_factor) for ci in c]
        w = [1.0 / r for r in r_v]
        w_sum = sum(w)
        r_fused = 1.0 / w_sum
        xl = x.tolist()
        h0 = self._stance_foot_z
        if cfg.blend_swing_measurements:
            alpha = [wi * ci / w_sum for wi, ci in zip(w, c)]
            beta = sum(wi * (1.0 - ci) for wi, ci in zip(w, c)) / w_sum
            v_fused = np.dot(alpha, v_base_meas) + beta * x[VEL]
            z_h = [ci * h0 + (1.0 - ci) * xl[8 + 3 * i] for i, ci in enumerate(c)]
        else:
            v_fused = np.dot([wi / w_sum for wi in w], v_base_meas)
            z_h = [h0] * NUM_LEGS
        z = self._z19
        z[0:12] = p_rel_world.reshape(12)
        z[12:15] = v_fused
        z[15:19] = z_h
        r = np.array(self._r_pos_list + [r_fused] * 3 + r_h)
        PHt = np.dot(P, self._Ht19, out=self._PHt19)
        S = np.dot(self._H19, PHt, out=self._S19)
        self._S19_diag += r
        chol, info = lapack.dpotrf(S, lower=0, clean=0, overwrite_a=1)
        z -= np.dot(self._H19, x)  # innovation y = z - H x
        # OpenBLAS' potrf does not flag NaN; a NaN/inf anywhere in S reaches the last
        # diagonal element of the factor.
        if info != 0 or not math.isfinite(chol[18, 18]) or not math.isfinite(float(np.dot(z, z))):
            self.failed_updates += 1
            return False
        # K^T = S^-1 (P H^T)^T  (S symmetric); (19, 18)
        kt, info = lapack.dpotrs(chol, PHt.T, lower=0)
        if info != 0:
            self.failed_updates += 1
            return False
        k = kt.T
        x += np.dot(k, z)
        P -= np.dot(k, PHt.T)
        np.add(P, P.T, out=self._tmp)
        np.multiply(self._tmp, 0.5, out=P)
        return True
