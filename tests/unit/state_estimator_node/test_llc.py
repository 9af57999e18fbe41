"""LLC variants produce exactly the specified per-motor commands."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common.constants import DEFAULT_JOINT_POSITIONS, JOINT_UPPER_LIMITS, TORQUE_LIMITS
from go2_common.types import MOTOR_MODE_SERVO

from state_estimator_node.config import LLCConfig
from state_estimator_node.llc import LowLevelController

ACTION = DEFAULT_JOINT_POSITIONS + np.linspace(-0.1, 0.1, 12)
TAU_FF = np.linspace(-5.0, 6.0, 12)
Q_REF = DEFAULT_JOINT_POSITIONS - 0.05


def _cmd(variant, **kw):
    llc = LowLevelController(LLCConfig(controller=variant, **kw))
    return llc.compute(ACTION, TAU_FF, Q_REF, tick=42, stamp=0.084)


def _common(cmd):
    np.testing.assert_array_equal(cmd.dq, np.zeros(12))
    np.testing.assert_array_equal(cmd.kp, np.full(12, 28.0))
    np.testing.assert_array_equal(cmd.kd, np.full(12, 1.0))
    assert cmd.tick == 42 and cmd.stamp == 0.084
    np.testing.assert_array_equal(cmd.mode, np.full(12, MOTOR_MODE_SERVO))
    for arr in (cmd.q, cmd.dq, cmd.kp, cmd.kd, cmd.tau):
        assert arr.shape == (12,) and arr.dtype == np.float64


def test_ours_policy_target_and_mpc_feedforward():
    cmd = _cmd("ours")
    _common(cmd)
    np.testing.assert_array_equal(cmd.q, ACTION)
    np.testing.assert_array_equal(cmd.tau, TAU_FF)


@pytest.mark.parametrize("variant", ["baseline", "baseline_dr"])
def test_baselines_have_zero_feedforward(variant):
    cmd = _cmd(variant)
    _common(cmd)
    np.testing.assert_array_equal(cmd.q, ACTION)
    np.testing.assert_array_equal(cmd.tau, np.zeros(12))


def test_mpc_pd_uses_q_ref_and_needs_no_policy():
    llc = LowLevelController(LLCConfig(controller="mpc_pd"))
    assert not llc.needs_policy and llc.uses_mpc
    cmd = llc.compute(None, TAU_FF, Q_REF, tick=42, stamp=0.084)
    _common(cmd)
    np.testing.assert_array_equal(cmd.q, Q_REF)
    np.testing.assert_array_equal(cmd.tau, TAU_FF)


DQ_REF = np.linspace(-4.0, 7.0, 12)


def test_mpc_pd_tracks_the_mpc_joint_velocities_and_compensates_joint_damping():
    llc = LowLevelController(LLCConfig(controller="mpc_pd"))
    cmd = llc.compute(None, TAU_FF, Q_REF, tick=42, stamp=0.084, dq_ref=DQ_REF)
    np.testing.assert_array_equal(cmd.q, Q_REF)
    np.testing.assert_array_equal(cmd.dq, DQ_REF)
    np.testing.assert_array_equal(cmd.kp, np.full(12, 28.0))
    np.testing.assert_array_equal(cmd.kd, np.full(12, 1.0))
    # tau = tau_ff + D dq_ref with the model's joint damping D = 2 N m s/rad: joint 0
    # -5 + 2 * (-4) = -13 N m; joint 11: 6 + 2 * 7 = 20 N m (within the limits).
    assert cmd.tau[0] == pytest.approx(-13.0) and cmd.tau[11] == pytest.approx(20.0)
    np.testing.assert_allclose(cmd.tau, TAU_FF + 2.0 * DQ_REF, atol=1e-12)
    # The motor then outputs Kp (q_ref - q) + Kd (dq_ref - dq) + tau: at q = q_ref and
    # dq = dq_ref exactly tau_ff + D dq_ref, which the joint damping -D dq turns into tau_ff.
    # Switches: no compensation; the paper's dq = 0 (then no compensation either).
    cmd = LowLevelController(LLCConfig(controller="mpc_pd", mpc_pd_damping_compensation=0.0)).compute(
        None, TAU_FF, Q_REF, dq_ref=DQ_REF)
    np.testing.assert_array_equal(cmd.dq, DQ_REF)
    np.testing.assert_array_equal(cmd.tau, TAU_FF)
    cmd = LowLevelController(LLCConfig(controller="mpc_pd", mpc_pd_velocity_reference=False)).compute(
        None, TAU_FF, Q_REF, dq_ref=DQ_REF)
    np.testing.assert_array_equal(cmd.dq, np.zeros(12))
    np.testing.assert_array_equal(cmd.tau, TAU_FF)
    # A bad dq_ref (never accepted by the safety layer) falls back to dq = 0, tau = tau_ff.
    bad = DQ_REF.copy()
    bad[3] = np.nan
    for dq_ref in (bad, np.ones(5), None):
        cmd = llc.compute(None, TAU_FF, Q_REF, dq_ref=dq_ref)
        np.testing.assert_array_equal(cmd.dq, np.zeros(12))
        np.testing.assert_array_equal(cmd.tau, TAU_FF)
    with pytest.raises(ValueError):
        LLCConfig(mpc_pd_damping_compensation=-1.0)


@pytest.mark.parametrize("variant", ["ours", "baseline", "baseline_dr"])
def test_policy_variants_ignore_dq_ref(variant):
    llc = LowLevelController(LLCConfig(controller=variant))
    cmd = llc.compute(ACTION, TAU_FF, Q_REF, tick=42, stamp=0.084, dq_ref=DQ_REF)
    _common(cmd)  # dq = 0
    np.testing.assert_array_equal(cmd.tau, TAU_FF if variant == "ours" else np.zeros(12))


def test_outputs_are_copies():
    action = ACTION.copy()
    cmd = LowLevelController().compute(action, TAU_FF, Q_REF)
    action[:] = 0.0
    np.testing.assert_array_equal(cmd.q, ACTION)


def test_gains_from_config():
    cmd = _cmd("ours", kp=20.0, kd=0.5)
    np.testing.assert_array_equal(cmd.kp, np.full(12, 20.0))
    np.testing.assert_array_equal(cmd.kd, np.full(12, 0.5))


def test_clipping_to_limits_and_off_switch():
    action = ACTION.copy()
    action[1] = JOINT_UPPER_LIMITS[1] + 1.0
    tau = TAU_FF.copy()
    tau[2] = 100.0
    llc = LowLevelController()
    cmd = llc.compute(action, tau, Q_REF)
    assert cmd.q[1] == JOINT_UPPER_LIMITS[1]
    assert cmd.tau[2] == TORQUE_LIMITS[2]
    np.testing.assert_array_equal(np.delete(cmd.q, 1), np.delete(action, 1))
    assert llc.clipped_commands == 1
    raw = LowLevelController(LLCConfig(clip_to_limits=False)).compute(action, tau, Q_REF)
    np.testing.assert_array_equal(raw.q, action)
    np.testing.assert_array_equal(raw.tau, tau)


def test_missing_inputs_raise_value_error():
    with pytest.raises(ValueError):
        LowLevelController(LLCConfig(controller="ours")).compute(ACTION, None, None)
    with pytest.raises(ValueError):
        LowLevelController(LLCConfig(controller="baseline")).compute(None, TAU_FF, Q_REF)
    with pytest.raises(ValueError):
        LowLevelController(LLCConfig(controller="mpc_pd")).compute(ACTION, None, Q_REF)
    # baseline needs no MPC at all
    cmd = LowLevelController(LLCConfig(controller="baseline")).compute(ACTION, None, None)
    np.testing.assert_array_equal(cmd.tau, np.zeros(12))


def test_unknown_variant_rejected():
    with pytest.raises(ValueError):
        LLCConfig(controller="nope")


def test_ours_with_the_velocity_reference_sends_the_policy_target_and_the_mpc_velocities():
    """``ours_velocity_reference``: q = the policy's action, dq = dq_ref, tau = tau_ff + D dq_ref
    (by hand: joint 0 -5 + 2 * (-4) = -13 N m); off (the paper's LLC): dq = 0, tau = tau_ff;
    the baselines never get it."""
    llc = lambda variant, **kw: LowLevelController(LLCConfig(controller=variant, **kw))  # noqa: E731
    cmd = llc("ours", ours_velocity_reference=True).compute(ACTION, TAU_FF, Q_REF, dq_ref=DQ_REF)
    np.testing.assert_array_equal(cmd.q, ACTION)
    np.testing.assert_array_equal(cmd.dq, DQ_REF)
    assert cmd.tau[0] == pytest.approx(-13.0)
    np.testing.assert_allclose(cmd.tau, TAU_FF + 2.0 * DQ_REF, atol=1e-12)
    plain = llc("ours").compute(ACTION, TAU_FF, Q_REF, dq_ref=DQ_REF)
    np.testing.assert_array_equal(plain.dq, np.zeros(12))
    np.testing.assert_array_equal(plain.tau, TAU_FF)
    base = llc("baseline", ours_velocity_reference=True).compute(ACTION, TAU_FF, Q_REF, dq_ref=DQ_REF)
    np.testing.assert_array_equal(base.dq, np.zeros(12))
    np.testing.assert_array_equal(base.tau, np.zeros(12))
