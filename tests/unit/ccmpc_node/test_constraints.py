"""Friction-pyramid rows, bounds and the exact projection of the output forces."""

from __future__ import annotations

import numpy as np

from ccmpc_node.constraints import constraint_matrix, force_bounds, friction_rows, project_forces


def test_paper_constraint_matrix_shape_and_rows():
    C = constraint_matrix(0.6)
    assert C.shape == (20, 12)
    # Foot 2 (RR) rows 10..14 act on forces 6..8 only.
    assert np.all(C[10:15, :6] == 0.0) and np.all(C[10:15, 9:] == 0.0)
    f = np.array([10.0, -5.0, 50.0])
    # mu fz -+ fx, mu fz -+ fy, fz (by hand).
    np.testing.assert_allclose(friction_rows(0.6) @ f, [30 - 10, 30 + 10, 30 + 5, 30 - 5, 50])


def test_bounds_stance_swing_and_tightening():
    contact = np.array([[True, False, False, True]])
    t = np.full((1, 4, 5), 2.0)
    l_c, u_c, l_b, u_b = force_bounds(contact, t, 5.0, 150.0)
    np.testing.assert_allclose(l_c[0, 0], [2, 2, 2, 2, 7])
    assert np.all(np.isinf(u_c[0, 0, :4])) and u_c[0, 0, 4] == 150.0
    np.testing.assert_allclose(l_c[0, 1], 0.0)
    np.testing.assert_allclose(u_c[0, 1, 4], 0.0)  # swing: fz in [0, 0]
    np.testing.assert_allclose(l_b[0, 1], 0.0) and np.testing.assert_allclose(u_b[0, 1], 0.0)


def test_projection_is_exact():
    f = np.array([[40.0, 0.0, 50.0], [1.0, 1.0, 1.0], [0.0, -3.0, 200.0], [0.0, 0.0, -4.0]])
    contact = np.array([True, False, True, True])
    t = np.zeros((4, 5))
    t[0] = [1.0, 0.0, 0.0, 0.0, 0.0]
    out = project_forces(f, contact, 0.6, 0.0, 150.0, t)
    # FR: fx capped at mu fz - t0 = 30 - 1 = 29; FL swing -> 0; RR fz capped at 150; RL fz >= 0.
    np.testing.assert_allclose(out[0], [29.0, 0.0, 50.0])
    assert np.all(out[1] == 0.0)
    np.testing.assert_allclose(out[2], [0.0, -3.0, 150.0])
    np.testing.assert_allclose(out[3], [0.0, 0.0, 0.0])
