"""Chance-constraint tightening against hand computations (scipy.stats.norm.ppf)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import norm

from ccmpc_node.chance import ChanceTightener, parameter_jacobian, tightening_multiplier
from ccmpc_node.config import ChanceConfig
from ccmpc_node.constraints import friction_rows
from ccmpc_node.rotations import rot_z_batch, skew

N, DT, MU = 10, 0.02, 0.6


def _tightener(robot, cfg=None):
    nominal = np.array([[0.19, -0.14, -0.28], [0.19, 0.14, -0.28], [-0.19, -0.14, -0.28], [-0.19, 0.14, -0.28]])
    return ChanceTightener(cfg or ChanceConfig(), MU, robot.mass, robot.inertia_body, DT, N, nominal)


def test_multiplier_by_hand():
    # alpha 0.95, 2 feet in contact: 10 rows -> PhiInv(1 - 0.05/10) = PhiInv(0.995) = 2.5758...
    assert abs(tightening_multiplier(0.95, 2) - norm.ppf(0.995)) < 1e-12
    assert abs(tightening_multiplier(0.95, 2) - 2.5758293035489) < 1e-9
    assert abs(tightening_multiplier(0.9, 1) - norm.ppf(1 - 0.1 / 5)) < 1e-12
    assert tightening_multiplier(0.95, 0) == 0.0


def test_single_foot_tightening_by_hand(robot):
    """t = PhiInv(1 - (1 - alpha)/5) sqrt(g^T K Sigma K^T g) for one foot in contact."""
    tt = _tightener(robot)
    rng = np.random.default_rng(3)
    K = np.zeros((1, 12, 6))
    K[0, 0:3] = rng.normal(size=(3, 6)) * 50.0  # only foot FR has gains
    L = rng.normal(size=(6, 6))
    Sigma = (L @ L.T)[None] * 1e-3
    G = friction_rows(MU)[None]  # yaw 0
    std = tt.row_std(K, Sigma, G)
    mult = norm.ppf(1 - (1 - 0.95) / 5)
    for j, g in enumerate(friction_rows(MU)):
        by_hand = np.sqrt(g @ K[0, 0:3] @ Sigma[0] @ K[0, 0:3].T @ g)
        assert abs(std[0, 0, j] - by_hand) < 1e-9 * max(1.0, by_hand)
        assert abs(mult * std[0, 0, j] - mult * by_hand) < 1e-9 * max(1.0, by_hand)
    np.testing.assert_allclose(std[0, 1:], 0.0)


def test_process_noise_equals_c_sigma_ct(robot):
    """The structured W equals C Sigma_theta C^T + Sigma_w with C by finite differences."""
    tt = _tightener(robot)
    rng = np.random.default_rng(4)
    u = rng.normal(size=(N, 4, 3)) * 30.0
    u[..., 2] = np.abs(u[..., 2]) + 20.0
    r = rng.normal(size=(N, 4, 3)) * 0.2
    C = parameter_jacobian(u, r, np.linalg.inv(robot.inertia_body), robot.mass, DT)
    W_ref = np.matmul(C * ChanceConfig().sigma_theta_diag(), np.swapaxes(C, 1, 2)) + tt.sigma_w
    np.testing.assert_allclose(tt.process_noise(r, u), W_ref, rtol=1e-10, atol=1e-14)

    # C by central finite differences of delta y = dt [I^-1 sum r x f; sum f / m] w.r.t. theta.
    def dy(theta, k):
        I = np.diag(theta[0:3])
        m = theta[3]
        rr = theta[4:].reshape(4, 3)
        tau = np.cross(rr, u[k]).sum(axis=0)
        return DT * np.concatenate([np.linalg.solve(I, tau), u[k].sum(axis=0) / m])

    k = 5
    theta0 = np.concatenate([np.diag(robot.inertia_body), [robot.mass], r[k].reshape(-1)])
    C_fd = np.zeros((6, 16))
    for i in range(16):
        e = np.zeros(16)
        e[i] = 1e-6 * max(1.0, abs(theta0[i]))
        C_fd[:, i] = (dy(theta0 + e, k) - dy(theta0 - e, k)) / (2 * e[i])
    np.testing.assert_allclose(C[k], C_fd, rtol=1e-6, atol=1e-9)


def _tighten(robot, cfg, contact):
    tt = _tightener(robot, cfg)
    rng = np.random.default_rng(5)
    yaws = 0.3 + 0.01 * np.arange(N)
    Rz = rot_z_batch(yaws)
    nominal = tt.nominal_r_yaw
    r = np.matmul(np.broadcast_to(nominal, (N, 4, 3)), np.swapaxes(Rz, 1, 2))
    u = np.zeros((N, 4, 3))
    u[..., 2] = np.where(contact, robot.mass * 9.81 / np.maximum(contact.sum(1, keepdims=True), 1), 0.0)
    u[..., 0] = rng.normal(size=(N, 4)) * 3.0 * contact
    return tt.tighten(contact, Rz, r, u, 0.01)


def test_tightening_is_zero_at_step_zero_and_for_swing_feet(robot):
    contact = np.zeros((N, 4), dtype=bool)
    contact[:, [0, 3]] = True
    contact[6:, :] = ~contact[6:, :]
    t = _tighten(robot, ChanceConfig(max_tightening=1e9), contact)
    np.testing.assert_allclose(t[0], 0.0)  # Sigma_0 = 0
    assert np.all(t[~contact] == 0.0)
    assert np.all(t[1:][contact[1:]] > 0.0)


def test_tightening_grows_monotonically_with_sigma_theta(robot):
    contact = np.zeros((N, 4), dtype=bool)
    contact[:, [0, 3]] = True
    prev = None
    for scale in (0.0, 0.5, 1.0, 2.0, 4.0):
        base = ChanceConfig(max_tightening=1e9)
        cfg = ChanceConfig(
            max_tightening=1e9,
            max_inertia_error=tuple(scale * x for x in base.max_inertia_error),
            max_mass_error=scale * base.max_mass_error,
            max_foot_position_error=tuple(scale * x for x in base.max_foot_position_error),
        )
        t = _tighten(robot, cfg, contact)
        if prev is not None:
            assert np.all(t >= prev - 1e-12)
            assert np.sum(t) > np.sum(prev)
        prev = t


def test_shared_yaw_frame_pieces_match(robot):
    """The controller's precomputed yaw-frame pieces give the same tightening."""
    from ccmpc_node.srbd import HorizonModel

    model = HorizonModel(robot.mass, robot.inertia_body, DT, "zoh")
    rng = np.random.default_rng(8)
    yaws = 1.0 + 0.01 * np.arange(N)
    r = rng.normal(size=(N, 4, 3)) * 0.2
    Rz, A_rw, B_w, B_rpy, r_yaw, Bw_yaw = model.blocks_with_yaw_frame(yaws, r)
    np.testing.assert_allclose(Rz, rot_z_batch(yaws), atol=1e-15)
    np.testing.assert_allclose(A_rw, DT * np.swapaxes(rot_z_batch(yaws), 1, 2), atol=1e-15)
    contact = np.zeros((N, 4), dtype=bool)
    contact[:, [1, 2]] = True
    u = np.abs(rng.normal(size=(N, 4, 3))) * 20.0
    tt = _tightener(robot)
    a = tt.tighten(contact, Rz, r, u, 0.01)
    b = tt.tighten(contact, Rz, r, u, 0.01, r_yaw, Bw_yaw)
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    assert a.max() > 0.5


def test_process_noise_fast_path_matches(robot):
    tt = _tightener(robot)
    rng = np.random.default_rng(9)
    u = rng.normal(size=(N, 4, 3)) * 30.0
    r = rng.normal(size=(N, 4, 3)) * 0.2
    Bw = np.matmul(DT * np.linalg.inv(robot.inertia_body), skew(r))
    np.testing.assert_allclose(tt.process_noise(r, u, Bw), tt.process_noise(r, u), rtol=1e-10, atol=1e-15)


def test_tighten_first_step_option(robot):
    contact = np.zeros((N, 4), dtype=bool)
    contact[:, [0, 3]] = True
    t0 = _tighten(robot, ChanceConfig(max_tightening=1e9), contact)
    t1 = _tighten(robot, ChanceConfig(max_tightening=1e9, tighten_first_step=True), contact)
    assert np.all(t0[0] == 0.0) and np.all(t1[0][contact[0]] > 0.0)
    assert np.all(t1 >= t0 - 1e-12)


def test_dare_gain_matches_scipy_where_the_dare_has_a_solution():
    """Four stance feet: (I, B) is controllable, so scipy's DARE solver gives the gain."""
    import scipy.linalg

    from ccmpc_node.chance import dare_gain, dare_gain_iterative

    rng = np.random.default_rng(3)
    feet = np.array([[0.19, -0.14, -0.3], [0.19, 0.14, -0.3], [-0.19, -0.14, -0.3], [-0.19, 0.14, -0.3]])
    feet += 0.01 * rng.standard_normal(feet.shape)
    dt, mass, inertia_inv = 0.02, 15.0, np.diag(1.0 / np.array([0.1, 0.3, 0.3]))
    B = np.zeros((6, 12))
    for i, r in enumerate(feet):
        B[0:3, 3 * i:3 * i + 3] = dt * inertia_inv @ np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        B[3:6, 3 * i:3 * i + 3] = dt / mass * np.eye(3)
    Q, R = np.diag([1e-2, 1e-2, 1e-2, 10.0, 1.0, 1.0]), 1e-3 * np.eye(12)
    S = scipy.linalg.solve_discrete_are(np.eye(6), B, Q, R)
    K_scipy = np.linalg.solve(R + B.T @ S @ B, B.T @ S)
    np.testing.assert_allclose(dare_gain_iterative(B, Q, R), K_scipy, rtol=1e-5, atol=1e-8)
    np.testing.assert_allclose(dare_gain(B, Q, R), K_scipy, rtol=1e-12, atol=1e-12)


def test_the_default_dare_gain_is_the_value_iteration_s_also_with_a_state_no_foot_moves():
    """The default config's nominal gain from scipy equals the value iteration's (an
    independent algorithm, to its convergence tolerance), also with a state no force
    moves (its gain column is then zero)."""
    from ccmpc_node.chance import dare_gain, dare_gain_iterative
    from ccmpc_node.config import CcmpcConfig
    from ccmpc_node.controller import CcmpcController

    tightener = CcmpcController.from_model(CcmpcConfig()).chance
    B, Q, R = tightener._B_nominal, tightener.Q_lqr, tightener.R_lqr
    K = dare_gain(B, Q, R)
    np.testing.assert_allclose(K, dare_gain_iterative(B, Q, R), rtol=0, atol=1e-4 * np.abs(K).max())
    B_stuck = B.copy()
    B_stuck[5] = 0.0  # no force moves the vertical velocity
    K_stuck = dare_gain(B_stuck, Q, R)
    np.testing.assert_allclose(K_stuck, dare_gain_iterative(B_stuck, Q, R), rtol=0, atol=1e-4 * np.abs(K).max())
    assert np.abs(K_stuck[:, 5]).max() < 1e-6 * np.abs(K).max()


def test_the_ablation_yamls_are_the_overrides_and_the_default_margins():
    """ablations/*.yaml == the *_OVERRIDES dicts; the default bounds fz by 10 m g (m from the
    model); its DARE margins are tens of newtons (the reference implementation's
    scale) on the planned steps and zero on the applied first step."""
    from pathlib import Path

    from go2_common.config import config_from_dict, load_ros_parameters, unflatten
    from ccmpc_node.config import ORIGINAL_CCMPC_OVERRIDES, V1_TUNED_OVERRIDES, CcmpcConfig
    from ccmpc_node.controller import CcmpcController
    from ccmpc_node.rollout import SrbdRollout

    ablations = Path(__file__).resolve().parents[3] / "src/ccmpc_node/config/ablations"
    for name, overrides in (("v1_tuned", V1_TUNED_OVERRIDES), ("original_ccmpc", ORIGINAL_CCMPC_OVERRIDES)):
        params = load_ros_parameters(ablations / f"{name}.yaml", "ccmpc")
        assert (unflatten(params) if any("." in k for k in params) else params) == overrides
        config_from_dict(CcmpcConfig, overrides)  # valid
    assert config_from_dict(CcmpcConfig, V1_TUNED_OVERRIDES).mpc.f_max == 150.0
    controller = CcmpcController.from_model(CcmpcConfig())
    assert controller.f_max == pytest.approx(10.0 * controller.mass * 9.81)
    margins = []
    original = controller.chance.tighten

    def spy(*args, **kwargs):
        margins.append(original(*args, **kwargs))
        return margins[-1]

    controller.chance.tighten = spy
    rollout = SrbdRollout(controller, np.array([0.5, 0.0, 0.0]), substeps=10)
    for _ in range(10):
        rollout.advance(rollout.control(), controller.dt)
    t = np.array(margins).max(axis=0).max(axis=(1, 2))  # per horizon step
    assert t[0] == 0.0 and 10.0 < t[-1] < 60.0
