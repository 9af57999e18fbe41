"""OSQP wrapper and the MPC QP layout."""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from ccmpc_node.config import CcmpcConfig, QpConfig
from ccmpc_node.qp import NU, NX, MpcQp, OsqpQp, QpStatus
from ccmpc_node.srbd import HorizonModel

TIGHT = dict(QpConfig(eps_abs=1e-8, eps_rel=1e-8, max_iter=20000).osqp_settings())


def test_tiny_qp_hand_optimum():
    # min (x1-1)^2 + (x2-2)^2  s.t.  x1 + x2 <= 2,  x >= 0.
    # Unconstrained optimum (1, 2) violates x1 + x2 <= 2; projection onto the line
    # x1 + x2 = 2 along (1, 1): (1, 2) - 0.5 (1, 1) = (0.5, 1.5); both >= 0.
    P = sp.diags([2.0, 2.0], format="csc")
    q = np.array([-2.0, -4.0])
    A = sp.csc_matrix(np.array([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]))
    l = np.array([-np.inf, 0.0, 0.0])
    u = np.array([2.0, np.inf, np.inf])
    qp = OsqpQp(P, q, A, l, u, TIGHT)
    res = qp.solve()
    assert res.status == QpStatus.SOLVED
    np.testing.assert_allclose(res.x, [0.5, 1.5], atol=1e-6)
    # Objective 1/2 x'Px + q'x + const: (0.5-1)^2 + (1.5-2)^2 - 1 - 4 = 0.5 - 5.
    assert abs(res.objective - (0.5 - 5.0)) < 1e-6
    assert res.iterations > 0 and res.solve_time_s >= 0.0

    # In-place update of values (same pattern): x1 + 2 x2 <= 2 -> optimum by hand:
    # minimise on the line x1 = 2 - 2 x2: d/dx2 [(1 - 2 x2)^2 + (x2 - 2)^2] = 0
    # -> -4 (1 - 2 x2) + 2 (x2 - 2) = 0 -> 10 x2 = 8 -> x2 = 0.8, x1 = 0.4.
    Ax = A.copy()
    Ax[0, 1] = 2.0
    qp.update(Ax=sp.csc_matrix(Ax).data)
    res = qp.solve()
    np.testing.assert_allclose(res.x, [0.4, 0.8], atol=1e-6)


def test_infeasible_qp_reports_status_without_raising():
    P = sp.diags([1.0], format="csc")
    A = sp.csc_matrix(np.array([[1.0], [1.0]]))
    qp = OsqpQp(P, np.zeros(1), A, np.array([1.0, -np.inf]), np.array([np.inf, 0.0]), TIGHT)
    res = qp.solve()
    assert res.status == QpStatus.PRIMAL_INFEASIBLE
    assert not res.usable(1.0)


def _random_problem(rng, N):
    yaws = rng.uniform(-np.pi, np.pi) + 0.02 * np.arange(N)
    r = rng.normal(size=(N, 4, 3)) * 0.2
    return yaws, r


def test_mpc_constraint_matrix_matches_dense_model(robot):
    """The CSC index maps put every model entry in its place (independent dense build)."""
    cfg = CcmpcConfig()
    N, dt = 4, 0.02
    rng = np.random.default_rng(0)
    for method in ("zoh", "euler"):
        model = HorizonModel(robot.mass, robot.inertia_body, dt, method)
        qp = MpcQp(N, dt, np.ones(13), 1e-4, 0.6, robot.mass, method == "zoh", cfg.qp, box_rows=True)
        pattern_before = (qp._A_indices.copy(), qp._A_indptr.copy())
        yaws, r = _random_problem(rng, N)
        Rz, A_rw, B_w, B_rpy = model.blocks(yaws, r)
        x0 = rng.normal(size=NX)
        contact = rng.random((N, 4)) > 0.5
        qp.set_problem(A_rw, B_w, B_rpy, x0, np.zeros((N, NX)), -9.81, contact, None)
        A_qp = qp.constraint_matrix().toarray()
        A_d, B_d = model.full_matrices(yaws, r)
        s = qp.force_scale
        expected = np.zeros_like(A_qp)
        for k in range(N):
            rows = slice(k * NX, (k + 1) * NX)
            expected[rows, k * NX:(k + 1) * NX] = np.eye(NX)
            if k >= 1:
                expected[rows, (k - 1) * NX:k * NX] = -A_d[k][:12, :12]
            expected[rows, N * NX + k * NU:N * NX + (k + 1) * NU] = -B_d[k][:12] * s
        m_dyn = N * NX
        np.testing.assert_allclose(A_qp[:m_dyn], expected[:m_dyn], atol=1e-12)
        # Dynamics rhs: A_0 x_0 + gravity column * g_state on step 0, gravity only later.
        l, u = qp.bounds()
        g_col = A_d[0][:12, 12]
        np.testing.assert_allclose(l[:NX], A_d[0][:12, :12] @ x0 + g_col * -9.81, atol=1e-12)
        np.testing.assert_allclose(l[NX:m_dyn], np.tile(g_col * -9.81, N - 1), atol=1e-12)
        np.testing.assert_array_equal(l[:m_dyn], u[:m_dyn])
        # The pattern never changes.
        assert np.array_equal(pattern_before[0], qp._A_indices)
        assert np.array_equal(pattern_before[1], qp._A_indptr)


def test_the_private_fast_path_and_the_public_api_agree(monkeypatch):
    """OsqpQp uses osqp's compiled ``_solver`` under the pinned osqp 1.1.x; without it
    (another version) the public API stands in: the same hand-computed optima (see
    test_tiny_qp_hand_optimum), through an update and a warm start."""
    import osqp

    from ccmpc_node import qp as qp_module

    assert osqp.__version__.startswith("1.1."), "the fast path is pinned to osqp 1.1.x"
    P = sp.diags([2.0, 2.0], format="csc")
    q = np.array([-2.0, -4.0])
    A = sp.csc_matrix(np.array([[1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]))
    l, u = np.array([-np.inf, 0.0, 0.0]), np.array([2.0, np.inf, np.inf])
    fast = OsqpQp(P, q, A, l, u, TIGHT)
    assert qp_module._has_ext_api(fast._ext) and not isinstance(fast._ext, qp_module._PublicOsqp)
    monkeypatch.setattr(qp_module, "_has_ext_api", lambda ext: False)
    public = OsqpQp(P, q, A, l, u, TIGHT)
    assert isinstance(public._ext, qp_module._PublicOsqp)
    Ax = A.copy()
    Ax[0, 1] = 2.0
    for solver in (fast, public):
        res = solver.solve()
        assert res.status == QpStatus.SOLVED
        np.testing.assert_allclose(res.x, [0.5, 1.5], atol=1e-6)
        solver.update(Ax=sp.csc_matrix(Ax).data, u=np.array([2.0, np.inf, np.inf]))
        solver.warm_start(x=np.array([0.4, 0.8]))
        np.testing.assert_allclose(solver.solve().x, [0.4, 0.8], atol=1e-6)


def test_an_external_force_enters_the_dynamics_rhs_like_a_foot_force(robot):
    """A constant force F at the CoM adds dt/m F to every step's velocity rows and
    dt^2/(2m) F to the position rows (ZOH), by hand; nothing with F = None."""
    cfg = CcmpcConfig()
    N, dt = 3, 0.02
    rng = np.random.default_rng(5)
    model = HorizonModel(robot.mass, robot.inertia_body, dt, "zoh")
    qp = MpcQp(N, dt, np.ones(13), 1e-4, 0.6, robot.mass, True, cfg.qp, box_rows=True)
    yaws, r = _random_problem(rng, N)
    _, A_rw, B_w, B_rpy = model.blocks(yaws, r)
    x0 = rng.normal(size=NX)
    contact = np.ones((N, 4), bool)
    qp.set_problem(A_rw, B_w, B_rpy, x0, np.zeros((N, NX)), -9.81, contact, None)
    plain = qp.bounds()[0][:N * NX].copy()
    force = np.array([-60.0, 25.0, 0.0])
    qp.set_problem(A_rw, B_w, B_rpy, x0, np.zeros((N, NX)), -9.81, contact, None, force)
    l, u = qp.bounds()
    delta = (l[:N * NX] - plain).reshape(N, NX)
    expected = np.zeros(NX)
    expected[3:6] = 0.5 * dt * dt * force / robot.mass
    expected[9:12] = dt * force / robot.mass
    np.testing.assert_allclose(delta, np.tile(expected, (N, 1)), atol=1e-12)
    np.testing.assert_array_equal(l[:N * NX], u[:N * NX])


def test_standing_under_a_known_force_the_plan_pushes_back(robot):
    """With F known to the model, the optimal standing plan's horizontal forces sum to -F
    (zero velocity reference: anything else accelerates the CoM; four stance feet can also
    cancel the moment, a trot's diagonal pair cannot do it about its own axis).  Nominal MPC:
    the chance margins (about 20-30 N per friction row at the default sigmas) would take
    most of a standing foot's 0.6 x 37 N friction pyramid from the steps after the first."""
    from ccmpc_node.controller import BaseState, CcmpcController
    from ccmpc_node.config import ChanceConfig, ExternalForceConfig, GaitConfig

    cfg = CcmpcConfig(external_force=ExternalForceConfig(enabled=True), gait=GaitConfig(stand_when_idle=True),
                      chance=ChanceConfig(chance_constrained=False))
    ctl = CcmpcController(cfg, robot)
    force = np.array([-40.0, 0.0, 0.0])
    q = np.tile([0.0, 0.8, -1.5], 4)
    base = BaseState(position=np.array([0.0, 0.0, 0.3]), lin_vel_world=np.zeros(3),
                     quat_wxyz=np.array([1.0, 0, 0, 0]), ang_vel_world=np.zeros(3))
    ctl.force_observer.estimate[:] = force   # as if estimated
    ctl.force_observer.update = lambda t, v, f: ctl.force_observer.estimate  # held for the test
    out = ctl.step(base, q, (0.0, 0.0, 0.0), 0.0)
    planned = out.grf_horizon.sum(axis=1)      # (N, 3)
    assert out.contact.all()
    np.testing.assert_allclose(planned[:-1, 0], 40.0, rtol=0.01)  # the last step: 2 % short (the horizon end)
    assert abs(planned[:, 1].mean()) < 1.0
