"""SRBD linearisation, discretisation and the nonlinear simulator."""

from __future__ import annotations

import numpy as np
from scipy.linalg import expm

from ccmpc_node.rotations import rot_z
from go2_common.rotations import rpy_to_rotation_matrix
from ccmpc_node.srbd import HorizonModel, SrbdSimulator, SrbdState, continuous_matrices, discretize


def test_zoh_is_exact_matrix_exponential(robot):
    rng = np.random.default_rng(1)
    yaws = np.array([0.3, -1.2])
    r = rng.normal(size=(2, 4, 3)) * 0.2
    A_c, B_c = continuous_matrices(yaws, r, robot.mass, robot.inertia_body)
    dt = 0.02
    A_d, B_d = discretize(A_c, B_c, dt, "zoh")
    for k in range(2):
        # Van Loan: expm([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]].
        M = np.zeros((25, 25))
        M[:13, :13] = A_c[k]
        M[:13, 13:] = B_c[k]
        E = expm(M * dt)
        np.testing.assert_allclose(A_d[k], E[:13, :13], atol=1e-12)
        np.testing.assert_allclose(B_d[k], E[:13, 13:], atol=1e-12)
    # The fast per-horizon builder gives the same matrices.
    model = HorizonModel(robot.mass, robot.inertia_body, dt, "zoh")
    A_f, B_f = model.full_matrices(yaws, r)
    np.testing.assert_allclose(A_f, A_d, atol=1e-12)
    np.testing.assert_allclose(B_f, B_d, atol=1e-12)
    A_e, B_e = discretize(A_c, B_c, dt, "euler")
    A_fe, B_fe = HorizonModel(robot.mass, robot.inertia_body, dt, "euler").full_matrices(yaws, r)
    np.testing.assert_allclose(A_fe, A_e, atol=1e-12)
    np.testing.assert_allclose(B_fe, B_e, atol=1e-12)


def test_linear_model_forces_by_hand(robot):
    # One foot at r = (0.2, 0, -0.3) pushing f = (0, 0, 100): omega_dot = I^-1 (r x f)
    # = I^-1 (0*100 - (-0.3)*0, -0.3*0 - 0.2*100, 0) = I^-1 (0, -20, 0).
    r = np.zeros((1, 4, 3))
    r[0, 0] = [0.2, 0.0, -0.3]
    A_c, B_c = continuous_matrices(np.zeros(1), r, robot.mass, robot.inertia_body)
    u = np.zeros(12)
    u[2] = 100.0
    xdot = B_c[0] @ u
    np.testing.assert_allclose(xdot[6:9], [0.0, -20.0 / robot.inertia_body[1, 1], 0.0])
    np.testing.assert_allclose(xdot[9:12], [0.0, 0.0, 100.0 / robot.mass])
    x = np.zeros(13)
    x[12] = -9.81
    np.testing.assert_allclose((A_c[0] @ x)[11], -9.81)


def test_simulator_free_fall_and_static_support(robot):
    sim = SrbdSimulator(robot.mass, robot.inertia_body, np.zeros(3), 9.81)
    s0 = SrbdState(np.array([0, 0, 1.0]), np.eye(3), np.zeros(3), np.zeros(3))
    s1 = sim.step(s0, np.zeros((4, 3)), np.zeros((4, 3)), 0.1, substeps=100)
    np.testing.assert_allclose(s1.lin_vel, [0, 0, -0.981], atol=1e-9)
    # Four symmetric feet carrying m g / 4 each: no motion.
    feet = np.array([[0.2, -0.1, 0.0], [0.2, 0.1, 0.0], [-0.2, -0.1, 0.0], [-0.2, 0.1, 0.0]])
    f = np.tile([0.0, 0.0, robot.mass * 9.81 / 4], (4, 1))
    s2 = sim.step(s0, f, feet, 0.1)
    np.testing.assert_allclose(s2.lin_vel, 0.0, atol=1e-12)
    np.testing.assert_allclose(s2.ang_vel, 0.0, atol=1e-12)


def test_rot_z_is_the_pure_yaw_rotation():
    np.testing.assert_allclose(rot_z(0.7), rpy_to_rotation_matrix([0, 0, 0.7]), atol=1e-15)
    np.testing.assert_allclose(rot_z(0.7) @ [1.0, 0.0, 0.0], [np.cos(0.7), np.sin(0.7), 0.0], atol=1e-15)
