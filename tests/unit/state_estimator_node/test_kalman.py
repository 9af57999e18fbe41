"""The 18-state Kalman filter against independently computed predict/update numbers."""

from __future__ import annotations

import numpy as np
import pytest

from state_estimator_node.config import KalmanConfig
from state_estimator_node.kalman import PositionVelocityKF, measurement_matrix

G = np.array([0.0, 0.0, -9.81])


def reference_step(x, P, dt, a_world, p_rel_world, v_meas, contact, cfg: KalmanConfig, u_foot=None):
    """One predict + update written out from the model definition (dense matrices, textbook KF);
    ``u_foot`` (4, 3): known foot velocities, a second input ``dt [0; 0; I] u_foot``."""
    F = np.eye(18)
    F[0:3, 3:6] = dt * np.eye(3)
    B = np.zeros((18, 3))
    B[3:6, :] = dt * np.eye(3)
    infl = 1.0 + (1.0 - contact) * cfg.swing_noise_factor
    q = np.concatenate(
        [
            np.full(3, cfg.process_noise_position * dt),
            np.full(3, cfg.process_noise_velocity * dt),
            np.repeat(cfg.process_noise_foot * dt * infl, 3),
        ]
    )
    Q = np.diag(q)
    H = np.zeros((28, 18))
    for i in range(4):
        for k in range(3):
            H[3 * i + k, k] = -1.0  # - p_base
            H[3 * i + k, 6 + 3 * i + k] = 1.0  # + p_foot_i
            H[12 + 3 * i + k, 3 + k] = 1.0  # v_base
        H[24 + i, 6 + 3 * i + 2] = 1.0  # p_foot_i,z
    R = np.diag(
        np.concatenate(
            [
                np.full(12, cfg.measurement_noise_foot_position),
                np.repeat(cfg.measurement_noise_foot_velocity * infl, 3),
                cfg.measurement_noise_foot_height * infl,
            ]
        )
    )
    x_m = F @ x + B @ a_world
    if u_foot is not None:
        B_foot = np.zeros((18, 12))
        B_foot[6:18, :] = dt * np.eye(12)
        x_m = x_m + B_foot @ np.asarray(u_foot).reshape(12)
    P_m = F @ P @ F.T + Q
    h0 = cfg.ground_height + cfg.foot_radius
    if cfg.blend_swing_measurements:
        v_z = np.concatenate([c * v_meas[i] + (1 - c) * x_m[3:6] for i, c in enumerate(contact)])
        h_z = np.array([c * h0 + (1 - c) * x_m[8 + 3 * i] for i, c in enumerate(contact)])
    else:
        v_z = v_meas.reshape(12)
        h_z = np.full(4, h0)
    z = np.concatenate([p_rel_world.reshape(12), v_z, h_z])
    S = H @ P_m @ H.T + R
    K = P_m @ H.T @ np.linalg.inv(S)
    x_p = x_m + K @ (z - H @ x_m)
    P_p = (np.eye(18) - K @ H) @ P_m
    return x_p, P_p, x_m, P_m


def _random_case(rng):
    x0 = np.concatenate([[0.1, -0.2, 0.31], [0.4, 0.05, -0.02], rng.normal(0.0, 0.2, 12)])
    A = rng.normal(0.0, 0.01, (18, 18))
    P0 = A @ A.T + np.diag(rng.uniform(1e-4, 1e-2, 18))
    return x0, P0


@pytest.mark.parametrize("backend", ["fast", "filterpy"])
@pytest.mark.parametrize("blend", [True, False])
def test_one_step_matches_textbook_formulas(backend, blend):
    rng = np.random.default_rng(3)
    cfg = KalmanConfig(backend=backend, blend_swing_measurements=blend)
    kf = PositionVelocityKF(cfg)
    x0, P0 = _random_case(rng)
    kf.reset(x0[0:3], x0[3:6], x0[6:].reshape(4, 3))
    kf.kf.P[:] = P0
    dt = 0.002
    a_world = np.array([0.3, -0.1, 0.2])
    p_rel = rng.normal(0.0, 0.2, (4, 3))
    v_meas = rng.normal(0.4, 0.1, (4, 3))
    contact = np.array([1.0, 0.0, 0.3, 0.9])
    assert kf.step(dt, a_world, p_rel, v_meas, contact)
    x_ref, P_ref, _, _ = reference_step(x0, P0, dt, a_world, p_rel, v_meas, contact, cfg)
    np.testing.assert_allclose(kf.x, x_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kf.P, P_ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("backend", ["fast", "filterpy"])
def test_one_step_with_foot_velocity_input_matches_textbook_formulas(backend):
    rng = np.random.default_rng(5)
    cfg = KalmanConfig(backend=backend)
    kf = PositionVelocityKF(cfg)
    x0, P0 = _random_case(rng)
    kf.reset(x0[0:3], x0[3:6], x0[6:].reshape(4, 3))
    kf.kf.P[:] = P0
    dt = 0.002
    a_world = np.array([0.3, -0.1, 0.2])
    p_rel = rng.normal(0.0, 0.2, (4, 3))
    v_meas = rng.normal(0.4, 0.1, (4, 3))
    u_foot = rng.normal(0.0, 0.05, (4, 3))
    contact = np.array([1.0, 0.0, 0.3, 0.9])
    assert kf.step(dt, a_world, p_rel, v_meas, contact, foot_velocity_world=u_foot)
    x_ref, P_ref, _, _ = reference_step(x0, P0, dt, a_world, p_rel, v_meas, contact, cfg, u_foot)
    np.testing.assert_allclose(kf.x, x_ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(kf.P, P_ref, rtol=0, atol=1e-12)


def test_foot_velocity_input_moves_the_feet_by_hand():
    """Feet predicted at p_foot + u dt; a measurement that agrees with it changes nothing."""
    kf = PositionVelocityKF(KalmanConfig())
    feet = np.array([[0.19, -0.14, 0.022], [0.19, 0.14, 0.022], [-0.19, -0.14, 0.022], [-0.19, 0.14, 0.022]])
    kf.reset([0.0, 0.0, 0.3], [0.5, 0.0, 0.0], feet)
    dt = 0.002
    u = np.array([[0.05, 0.0, 0.0], [0.05, 0.01, 0.0], [0.0, 0.0, 0.0], [0.04, -0.02, 0.0]])
    feet_pred = feet + dt * u  # e.g. FR: x 0.19 + 0.002 * 0.05 = 0.1901
    assert feet_pred[0, 0] == pytest.approx(0.1901, abs=1e-15)
    p_pred = np.array([0.001, 0.0, 0.3])
    kf.step(dt, np.zeros(3), feet_pred - p_pred, np.tile([0.5, 0.0, 0.0], (4, 1)), np.ones(4),
            foot_velocity_world=u)
    np.testing.assert_allclose(kf.x[0:3], p_pred, atol=1e-15)
    np.testing.assert_allclose(kf.x[3:6], [0.5, 0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(kf.x[6:].reshape(4, 3), feet_pred, atol=1e-15)


def test_several_steps_backends_agree_with_reference_and_varying_dt():
    rng = np.random.default_rng(7)
    cfgs = [KalmanConfig(backend="fast"), KalmanConfig(backend="filterpy")]
    kfs = [PositionVelocityKF(c) for c in cfgs]
    x, P = _random_case(rng)
    for kf in kfs:
        kf.reset(x[0:3], x[3:6], x[6:].reshape(4, 3))
        kf.kf.P[:] = P
    for k in range(50):
        dt = 0.002 * (1 + k % 3)
        a = rng.normal(0, 0.5, 3)
        p_rel = rng.normal(0, 0.2, (4, 3))
        v_meas = rng.normal(0, 0.3, (4, 3))
        contact = rng.uniform(0, 1, 4)
        x, P, _, _ = reference_step(x, P, dt, a, p_rel, v_meas, contact, cfgs[0])
        for kf in kfs:
            kf.step(dt, a, p_rel, v_meas, contact)
    for kf in kfs:
        np.testing.assert_allclose(kf.x, x, atol=1e-10)
        np.testing.assert_allclose(kf.P, P, atol=1e-12)
        np.testing.assert_allclose(kf.P, kf.P.T, atol=1e-15)


def test_predict_by_hand_and_consistent_measurement_leaves_state_unchanged():
    """p += v dt, v += a dt; a measurement that agrees with the prediction changes nothing."""
    kf = PositionVelocityKF(KalmanConfig())
    feet = np.array([[0.19, -0.14, 0.022], [0.19, 0.14, 0.022], [-0.19, -0.14, 0.022], [-0.19, 0.14, 0.022]])
    kf.reset([0.0, 0.0, 0.3], [1.0, 0.0, 0.0], feet)
    dt = 0.002
    a_world = np.array([0.5, 0.0, 0.0])
    # Prediction by hand: p = (0.002, 0, 0.3), v = (1.001, 0, 0); feet unchanged.
    p_pred = np.array([0.002, 0.0, 0.3])
    v_pred = np.array([1.001, 0.0, 0.0])
    p_rel_world = feet - p_pred  # exactly what the predicted state says
    v_meas = np.tile(v_pred, (4, 1))
    P_before = np.diagonal(kf.P).copy()
    kf.step(dt, a_world, p_rel_world, v_meas, np.ones(4))
    np.testing.assert_allclose(kf.x[0:3], p_pred, atol=1e-15)
    np.testing.assert_allclose(kf.x[3:6], v_pred, atol=1e-15)
    np.testing.assert_allclose(kf.x[6:].reshape(4, 3), feet, atol=1e-15)
    # P_v: 1e-2 + 9.8e-3 * dt before the update; four velocity measurements of variance 0.1
    # and the position rows make it smaller (information only adds).
    assert np.all(np.diagonal(kf.P)[3:6] < P_before[3:6])


def test_velocity_only_scalar_case_by_hand():
    """With P diagonal and feet/position very certain, the velocity update is the scalar fusion.

    Velocity rows: four measurements of v with variance r each; prior variance
    p_v. Position/foot states carry (almost) no velocity information when the
    prior cross-covariances are zero and dt = 0, so per axis
    v+ = (v-/p_v + sum z_i / r) / (1/p_v + 4/r).
    """
    cfg = KalmanConfig(initial_velocity_variance=0.04, measurement_noise_foot_velocity=0.1)
    kf = PositionVelocityKF(cfg)
    feet = np.zeros((4, 3))
    feet[:, 2] = cfg.foot_radius
    kf.reset([0.0, 0.0, 0.3], [0.0, 0.0, 0.0], feet)
    v_meas = np.array([[0.5, 0.1, 0.0], [0.7, 0.1, 0.0], [0.4, -0.1, 0.0], [0.6, 0.3, 0.0]])
    kf.step(0.0, np.zeros(3), feet - np.array([0.0, 0.0, 0.3]), v_meas, np.ones(4))
    p_v, r = 0.04, 0.1
    expected = (v_meas.sum(axis=0) / r) / (1.0 / p_v + 4.0 / r)
    np.testing.assert_allclose(kf.x[3:6], expected, atol=1e-12)
    np.testing.assert_allclose(np.diagonal(kf.P)[3:6], 1.0 / (1.0 / p_v + 4.0 / r), atol=1e-12)
    # e.g. x: (2.2 / 0.1) / (25 + 40) = 0.338461...
    assert kf.x[3] == pytest.approx(22.0 / 65.0, abs=1e-12)


def test_measurement_matrix_structure():
    H = measurement_matrix()
    assert H.shape == (28, 18)
    x = np.arange(18.0)
    y = H @ x
    np.testing.assert_array_equal(y[0:3], x[6:9] - x[0:3])  # FR foot minus base
    np.testing.assert_array_equal(y[9:12], x[15:18] - x[0:3])  # RL foot minus base
    np.testing.assert_array_equal(y[12:15], x[3:6])
    np.testing.assert_array_equal(y[21:24], x[3:6])
    np.testing.assert_array_equal(y[24:28], x[[8, 11, 14, 17]])


@pytest.mark.parametrize("backend", ["fast", "filterpy"])
def test_failed_update_is_skipped_not_raised(backend):
    kf = PositionVelocityKF(KalmanConfig(backend=backend))
    x_before = kf.x.copy()
    bad = np.full((4, 3), np.nan)
    kf.kf.P[0, 0] = np.nan  # poisoned covariance -> S not positive definite
    ok = kf.step(0.002, np.zeros(3), bad, bad, np.ones(4))
    assert not ok
    assert kf.failed_updates == 1
    assert kf.x.shape == x_before.shape
