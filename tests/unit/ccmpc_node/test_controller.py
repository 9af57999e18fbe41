"""CcmpcController: standing balance, constraints, swing legs, fallbacks, tracking."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common import leg_kinematics as lk
from go2_common.constants import DEFAULT_JOINT_POSITIONS, FOOT_RADIUS

from ccmpc_node.config import CcmpcConfig, ChanceConfig, RobotParams
from ccmpc_node.controller import BaseState, CcmpcController, MpcStatus
from ccmpc_node.rollout import SrbdRollout, desired_initial_state, joints_for_feet, nominal_feet_world

G = 9.81


def _rollout(ctrl, command, state=None):
    return SrbdRollout(ctrl, np.asarray(command, dtype=float), state=state)


def _own_rows(mu):
    """g vectors written out here (independent of constraints.friction_rows)."""
    return np.array([[-1, 0, mu], [1, 0, mu], [0, -1, mu], [0, 1, mu], [0, 0, 1.0]])


def test_standing_balance_and_lever_rule():
    """All-stance standing: sum fz = m g, front/rear split by the lever rule, fx = fy = 0."""
    com_x = 0.03
    robot = RobotParams(mass=15.0, inertia_body=np.diag([0.19, 0.5, 0.53]), com_offset_base=[com_x, 0.0, 0.0])
    cfg = CcmpcConfig()
    cfg.gait.stand_when_idle = True
    # Nominal MPC: with the original CCMPC's margins every stance foot needs fz >= t / mu
    # on the planned steps, which four feet cannot share at m g (docs/ccmpc.md); the
    # default gait trots in place instead of standing.
    cfg.chance.chance_constrained = False
    ctrl = CcmpcController(cfg, robot)
    ro = _rollout(ctrl, [0.0, 0.0, 0.0])
    # A few warm-started ticks (the very first, cold-started solve is only
    # accurate to the solver tolerance, ~3 % here).
    for _ in range(10):
        out = ro.control()
        ro.advance(out, 0.002)
    out = ro.control()
    assert out.standing and out.contact.all()
    assert out.status == MpcStatus.SOLVED
    f = out.grf_world
    mg = robot.mass * G
    assert abs(f[:, 2].sum() - mg) < 0.01 * mg
    np.testing.assert_allclose(f[:, :2], 0.0, atol=0.02 * mg / 4)
    # Lever rule about the rear feet: feet x are the nominal foot points (+-0.1934
    # from the base origin), the CoM is com_x ahead of the base origin.
    x_front, x_rear = 0.1934, -0.1934
    front_share = (com_x - x_rear) / (x_front - x_rear)
    front = f[0, 2] + f[1, 2]
    assert abs(front / f[:, 2].sum() - front_share) < 0.01
    # Left/right symmetric.
    assert abs(f[0, 2] - f[1, 2]) < 0.01 * mg and abs(f[2, 2] - f[3, 2]) < 0.01 * mg
    # The whole planned horizon holds the robot too.
    np.testing.assert_allclose(out.grf_horizon[:, :, 2].sum(axis=1), mg, rtol=0.02)


@pytest.mark.parametrize("chance", [False, True])
def test_forces_satisfy_tightened_constraints_and_swing_is_zero(robot, chance):
    cfg = CcmpcConfig()
    cfg.chance.chance_constrained = chance
    ctrl = CcmpcController(cfg, robot)
    ro = _rollout(ctrl, [0.8, 0.2, 0.5])
    G_rows = _own_rows(cfg.mpc.friction_coefficient)
    saw_tightening = False
    for _ in range(150):
        out = ro.control()
        assert out.status in (MpcStatus.SOLVED, MpcStatus.SOLVED_INACCURATE)
        f, c = out.grf_world, out.contact
        # Returned forces: exactly inside the (step-0) tightened constraints.
        for leg in range(4):
            if c[leg]:
                vals = G_rows @ f[leg]
                assert np.all(vals >= out.tightening[0, leg] - 1e-9)
                assert f[leg, 2] >= cfg.mpc.f_min - 1e-9 and f[leg, 2] <= ctrl.f_max + 1e-9
            else:
                assert np.all(f[leg] == 0.0)
                assert np.all(out.tau_ff[3 * leg:3 * leg + 3] == 0.0)
        # Planned horizon: the tightened rows hold up to the solver tolerance.
        vals = np.einsum("jc,nlc->nlj", G_rows, out.grf_horizon)
        cseq = np.asarray(ctrl.gait.evaluate(out.t).contact_sequence)
        margin = vals - out.tightening
        assert np.all(margin[cseq] >= -0.5)
        saw_tightening |= bool(out.tightening[1:].max() > 0.5)
        ro.advance(out, 0.002)
    assert saw_tightening == chance


def test_tau_ff_is_minus_jt_f(robot):
    ctrl = CcmpcController(CcmpcConfig(), robot)
    ro = _rollout(ctrl, [0.3, 0.0, 0.0])
    out = ro.control()
    J = lk.foot_jacobians_base(ro.q)
    R = ro.state.R
    for leg in range(4):
        expected = -J[leg].T @ (R.T @ out.grf_world[leg])
        np.testing.assert_allclose(out.tau_ff[3 * leg:3 * leg + 3], expected, atol=1e-9)


def test_pinocchio_model_path_matches_analytic():
    from go2_common.kinematics import Go2Model

    model = Go2Model()
    ctrl_pin = CcmpcController.from_model(CcmpcConfig(), model)
    assert abs(ctrl_pin.robot.mass - model.total_mass) < 1e-12
    ctrl_ana = CcmpcController(CcmpcConfig(), ctrl_pin.robot)
    ro = _rollout(ctrl_pin, [0.4, 0.1, 0.2])
    for _ in range(3):
        a = ro.control()
        b = ctrl_ana.step(ro.base_state(), ro.q, ro.command, ro.t)
        np.testing.assert_allclose(a.tau_ff, b.tau_ff, atol=1e-6)
        np.testing.assert_allclose(a.grf_world, b.grf_world, atol=1e-6)
        ro.advance(a, 0.002)


def test_references_are_consistent(robot):
    ctrl = CcmpcController(CcmpcConfig(), robot)
    ro = _rollout(ctrl, [0.5, 0.0, 0.0])
    out = ro.control()
    # Stance feet at the measured foot positions; q_ref reproduces the foot refs.
    feet_b = lk.foot_positions_base(out.q_ref)
    feet_w = feet_b @ ro.state.R.T + ro.state.position
    np.testing.assert_allclose(feet_w, out.foot_position_ref, atol=1e-9)
    np.testing.assert_allclose(out.foot_position_ref[out.contact, 2], FOOT_RADIUS, atol=1e-9)
    # Stance legs: dq_ref moves the feet opposite to the base (feet fixed in world).
    v_rel = lk.foot_velocities_base(out.q_ref, out.dq_ref)
    for leg in np.nonzero(out.contact)[0]:
        np.testing.assert_allclose(v_rel[leg], -ro.state.R.T @ ro.state.lin_vel, atol=1e-6)
    np.testing.assert_allclose(out.base_lin_vel_ref, [0.5, 0.0, 0.0], atol=1e-12)
    assert out.phase_time_left.shape == (4,) and out.contact.dtype == bool


def test_command_is_clamped_to_the_grid(robot):
    ctrl = CcmpcController(CcmpcConfig(), robot)
    ro = _rollout(ctrl, [0.2, 0.0, 0.0])
    out = ctrl.step(ro.base_state(), ro.q, [2.0, -0.9, 0.5], 0.0)
    np.testing.assert_allclose(out.command, [1.0, -0.5, 0.5])
    assert out.command_clamped
    out = ctrl.step(ro.base_state(), ro.q, [0.2, 0.0, 0.0], 0.002)
    assert not out.command_clamped


def test_infeasible_problem_falls_back_without_exceptions(robot):
    """Tightening larger than mu f_max makes the QP infeasible: fallback, finite output."""
    cfg = CcmpcConfig()
    cfg.chance = ChanceConfig(max_mass_error=500.0, max_linear_velocity_error=(50.0, 50.0, 50.0),
                              max_tightening=1e9)
    ctrl = CcmpcController(cfg, robot)
    ro = _rollout(ctrl, [0.5, 0.0, 0.0])
    out = ro.control()
    assert out.status == MpcStatus.FALLBACK_STATIC  # no previous solution yet
    assert out.qp_status is not None and out.qp_status.name.startswith("PRIMAL_INFEASIBLE")
    assert np.all(np.isfinite(out.grf_world)) and np.all(np.isfinite(out.tau_ff))
    n = out.contact.sum()
    np.testing.assert_allclose(out.grf_world[out.contact, 2], robot.mass * G / n)
    assert np.all(out.grf_world[~out.contact] == 0.0)


def test_fallback_reuses_recent_solution(robot):
    cfg = CcmpcConfig()
    ctrl = CcmpcController(cfg, robot)
    ro = _rollout(ctrl, [0.5, 0.0, 0.0])
    good = ro.control()
    assert good.status == MpcStatus.SOLVED
    ro.advance(good, 0.002)
    # Sabotage the next solve: a NaN in the QP data is rejected before OSQP.
    real = ctrl.qp.solve
    from ccmpc_node.qp import QpResult, QpStatus

    def failing():
        r = real()
        return QpResult(r.x * np.nan, r.y, QpStatus.NON_FINITE, r.iterations, 0, 0, 0, np.nan, np.nan, np.nan)

    ctrl.qp.solve = failing
    out = ro.control()
    assert out.status == MpcStatus.FALLBACK_PREVIOUS
    assert np.all(np.isfinite(out.grf_world))
    ctrl.qp.solve = real


def test_fmax_below_weight_share_is_handled(robot):
    """f_max < m g / n_stance: no exception, finite forces within the bounds."""
    cfg = CcmpcConfig()
    cfg.mpc.f_max = 0.5 * robot.mass * G / 2
    ctrl = CcmpcController(cfg, robot)
    ro = _rollout(ctrl, [0.0, 0.0, 0.0])
    for _ in range(20):
        out = ro.control()
        assert np.all(np.isfinite(out.grf_world)) and np.all(np.isfinite(out.tau_ff))
        assert np.all(out.grf_world[:, 2] <= cfg.mpc.f_max + 1e-9)
        ro.advance(out, 0.002)


def test_invalid_inputs_never_raise(robot):
    ctrl = CcmpcController(CcmpcConfig(), robot)
    good = BaseState(position=[0, 0, 0.3], lin_vel_world=[0, 0, 0], quat_wxyz=[1, 0, 0, 0], ang_vel_body=[0, 0, 0])
    q = DEFAULT_JOINT_POSITIONS.copy()
    bad_q = q.copy()
    bad_q[3] = np.nan
    cases = [
        (good, bad_q, [0, 0, 0], 0.0),
        (BaseState(position=[np.nan, 0, 0.3], lin_vel_world=[0, 0, 0], quat_wxyz=[1, 0, 0, 0],
                   ang_vel_body=[0, 0, 0]), q, [0, 0, 0], 0.0),
        (BaseState(position=[0, 0, 0.3], lin_vel_world=[0, 0, 0], quat_wxyz=[0, 0, 0, 0],
                   ang_vel_body=[0, 0, 0]), q, [0, 0, 0], 0.0),
        (good, q[:5], [0, 0, 0], 0.0),
        (good, q, [0, 0, 0], float("nan")),
        (BaseState(position=[0, 0, 0.3], lin_vel_world=[0, 0, 0]), q, [0, 0, 0], 0.0),
    ]
    for base, qq, cmd, t in cases:
        out = ctrl.step(base, qq, cmd, t)
        assert out.status == MpcStatus.FALLBACK_STATIC and out.detail
        assert np.all(np.isfinite(out.grf_world)) and np.all(np.isfinite(out.tau_ff))
        assert np.all(np.isfinite(out.q_ref))
    # Non-finite command: treated as zero, reported as clamped, solved normally.
    out = ctrl.step(good, q, [np.nan, 0.0, 0.0], 0.0)
    assert out.command_clamped and out.status in (MpcStatus.SOLVED, MpcStatus.SOLVED_INACCURATE)


def test_closed_loop_tracking_on_srbd(robot):
    """0.6 s of trot on the nonlinear SRBD: twist and height tracked, no fallbacks."""
    ctrl = CcmpcController(CcmpcConfig(), robot)
    cmd = np.array([0.6, -0.2, 0.4])
    ro = _rollout(ctrl, cmd)
    outs = []
    for _ in range(150):
        out = ro.control()
        outs.append(out)
        ro.advance(out, 0.004)
    assert all(o.status == MpcStatus.SOLVED for o in outs)
    s = ro.state
    v_body = s.R.T @ s.lin_vel
    assert abs(v_body[0] - cmd[0]) < 0.1 and abs(v_body[1] - cmd[1]) < 0.1
    assert abs(s.ang_vel[2] - cmd[2]) < 0.1
    assert abs(s.position[2] - ctrl.cfg.mpc.desired_height) < 0.02
    assert np.all(np.abs(s.rpy[:2]) < 0.05)


def test_record_conversion(robot):
    from go2_common.types import MPC_STATUS_SOLVED

    ctrl = CcmpcController(CcmpcConfig(), robot)
    ro = _rollout(ctrl, [0.2, 0.0, 0.0])
    rec = ro.control().to_record(tick=7)
    assert rec.tick == 7 and rec.status == MPC_STATUS_SOLVED
    assert rec.grf.shape == (4, 3) and rec.tau_ff.shape == (12,)


def test_rollout_helpers_start_at_the_desired_state(robot):
    s = desired_initial_state(np.array([0.5, 0.1, 0.3]), 0.3)
    np.testing.assert_allclose(s.lin_vel, [0.5, 0.1, 0.0])
    feet = nominal_feet_world(s, 0.0955)
    q = joints_for_feet(s, feet)
    np.testing.assert_allclose(lk.foot_positions_base(q) + s.position, feet, atol=1e-9)


def test_joint_references_against_the_reference_base():
    """A base 10 deg pitched and 3 cm low: with ``joint_reference_base = "reference"`` the
    stance legs' q_ref is the IK of their feet relative to the level base at the desired
    height (hand-built here with the same leg IK), with "measured" relative to the tilted
    one; at the desired pose the two agree."""
    robot = RobotParams(mass=15.0, inertia_body=np.diag([0.19, 0.5, 0.53]))
    outs = {}
    for base in ("measured", "reference"):
        cfg = CcmpcConfig(joint_reference_base=base)
        ctrl = CcmpcController(cfg, robot)
        level = desired_initial_state(np.zeros(3), cfg.mpc.desired_height)
        feet = nominal_feet_world(level, cfg.footholds.foot_lateral_offset)
        pitch = np.radians(10.0)
        R = np.array([[np.cos(pitch), 0.0, np.sin(pitch)], [0.0, 1.0, 0.0], [-np.sin(pitch), 0.0, np.cos(pitch)]])
        p = np.array([0.0, 0.0, cfg.mpc.desired_height - 0.03])
        q_meas = lk.inverse_kinematics((feet - p) @ R, clamp=True)
        quat = np.array([np.cos(pitch / 2), 0.0, np.sin(pitch / 2), 0.0])
        state = BaseState(position=p, lin_vel_world=np.zeros(3), quat_wxyz=quat, ang_vel_world=np.zeros(3))
        outs[base] = (ctrl.step(state, q_meas, np.zeros(3), 0.0), feet, p, R, cfg.mpc.desired_height)
    out_m, feet, p, R, height = outs["measured"]
    out_r = outs["reference"][0]
    stance = out_m.contact.astype(bool)
    q_m, q_r = out_m.q_ref.reshape(4, 3), out_r.q_ref.reshape(4, 3)
    expected_r = lk.inverse_kinematics(out_r.foot_position_ref - np.array([0.0, 0.0, height]), clamp=True)
    expected_m = lk.inverse_kinematics((out_m.foot_position_ref - p) @ R, clamp=True)
    np.testing.assert_allclose(q_r[stance], expected_r.reshape(4, 3)[stance], atol=1e-9)
    np.testing.assert_allclose(q_m[stance], expected_m.reshape(4, 3)[stance], atol=1e-9)
    assert np.abs(q_r[stance] - q_m[stance]).max() > 0.05
