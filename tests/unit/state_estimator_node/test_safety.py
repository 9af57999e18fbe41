"""Safety state machine: sequence, interpolation, damping triggers, input rejection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from go2_common.constants import CONTROL_DT, DEFAULT_JOINT_POSITIONS, LYING_JOINT_POSITIONS
from go2_common.types import MOTOR_MODE_SERVO, MPC_STATUS_NOT_READY, LowStateData, MpcOutputData, PolicyActionData

from state_estimator_node.config import LLCConfig, SafetyConfig
from state_estimator_node.estimator import EstimatorOutput
from state_estimator_node.safety import SafetyState, SafetyStateMachine, Transition, smoothstep

UPRIGHT = np.array([1.0, 0.0, 0.0, 0.0])
ACTION = DEFAULT_JOINT_POSITIONS + 0.05
TAU_FF = np.linspace(-3.0, 3.0, 12)
Q_REF = DEFAULT_JOINT_POSITIONS - 0.05

FAST = dict(passive_duration_s=0.1, stand_up_duration_s=1.0, hold_duration_s=0.2, max_mpc_age_ticks=5,
            policy_fallback_age_ticks=15, max_policy_age_ticks=15)


def low(k, q=LYING_JOINT_POSITIONS, quat=UPRIGHT, **kw):
    fields = dict(
        tick=k,
        stamp=k * CONTROL_DT,
        q=q,  # as given: the tests pass junk on purpose
        dq=np.zeros(12),
        quaternion=quat,
        gyroscope=np.zeros(3),
        accelerometer=np.array([0.0, 0.0, 9.81]),
        foot_force=np.full(4, 40.0),
    )
    fields.update(kw)
    return LowStateData(**fields)


def mpc(k, **kw):
    fields = dict(tick=k, stamp=k * CONTROL_DT, tau_ff=TAU_FF, q_ref=Q_REF, contact=np.ones(4), phase_time_left=np.full(4, 0.1))
    fields.update(kw)
    return MpcOutputData(**fields)


def pol(k, action=ACTION):
    return PolicyActionData(tick=k, stamp=k * CONTROL_DT, action=action)


def estimate(k, height=0.33):
    z3 = np.zeros(3)
    return EstimatorOutput(
        tick=k,
        stamp=k * CONTROL_DT,
        position=np.array([0.0, 0.0, height]),
        quaternion=UPRIGHT,
        rpy=z3,
        linear_velocity_world=z3,
        linear_velocity_body=z3,
        angular_velocity_body=z3,
        angular_velocity_world=z3,
        foot_positions_world=np.zeros((4, 3)),
        contact_probability=np.ones(4),
        covariance_diagonal=np.zeros(18),
        joint_positions=np.zeros(12),
        projected_gravity=np.array([0.0, 0.0, -1.0]),
        base_height=height,
    )


class Driver:
    """Feeds one tick at a time: LowState (+ optional MPC / policy), then tick(t)."""

    def __init__(self, controller="ours", **cfg):
        params = dict(FAST)
        params.update(cfg)
        self.sm = SafetyStateMachine(SafetyConfig(**params), LLCConfig(controller=controller))
        self.k = -1
        self.q = LYING_JOINT_POSITIONS

    def step(self, with_mpc=False, with_policy=False, lowstate=None, height=0.33):
        self.k += 1
        k = self.k
        if with_mpc:
            assert self.sm.on_mpc_output(mpc(k - 1 if k > 0 else 0)) or k == 0
        if with_policy and k % 10 == 0:
            assert self.sm.on_policy_action(pol(k))
        ls = lowstate if lowstate is not None else low(k, self.q)
        accepted = self.sm.on_lowstate(ls)
        if accepted:
            self.sm.on_estimate(estimate(k, height))
        return self.sm.tick(k * CONTROL_DT), accepted

    def run_until(self, state, max_ticks=2000, **kw):
        for _ in range(max_ticks):
            cmd, _ = self.step(**kw)
            if self.sm.state is state:
                return cmd
        raise AssertionError(f"never reached {state}; at {self.sm.state}")

    def to_locomotion(self, **kw):
        self.run_until(SafetyState.HOLD)
        self.q = DEFAULT_JOINT_POSITIONS
        return self.run_until(SafetyState.LOCOMOTION, with_mpc=True, with_policy=True, **kw)


def _damping_ok(cmd, kd=2.0):
    np.testing.assert_array_equal(cmd.kp, np.zeros(12))
    np.testing.assert_array_equal(cmd.kd, np.full(12, kd))
    np.testing.assert_array_equal(cmd.tau, np.zeros(12))
    np.testing.assert_array_equal(cmd.dq, np.zeros(12))


def test_smoothstep_values():
    assert smoothstep(0.0) == 0.0 and smoothstep(1.0) == 1.0
    assert smoothstep(0.5) == 0.5
    assert smoothstep(0.25) == pytest.approx(0.15625)  # 3/16 - 2/64
    assert smoothstep(-1.0) == 0.0 and smoothstep(2.0) == 1.0


def test_passive_before_any_input():
    sm = SafetyStateMachine()
    cmd = sm.tick(0.0)
    assert sm.state is SafetyState.PASSIVE
    np.testing.assert_array_equal(cmd.mode, np.full(12, MOTOR_MODE_SERVO))
    _damping_ok(cmd)
    np.testing.assert_array_equal(cmd.q, DEFAULT_JOINT_POSITIONS)


def test_full_sequence_with_hand_checked_interpolation():
    d = Driver()
    cmd, _ = d.step()
    assert d.sm.state is SafetyState.PASSIVE
    _damping_ok(cmd)
    np.testing.assert_array_equal(cmd.q, LYING_JOINT_POSITIONS)  # damping holds the measured q
    d.run_until(SafetyState.STAND_UP)
    tr = d.sm.transitions[-1]
    assert (tr.from_state, tr.to_state, tr.reason) == (SafetyState.PASSIVE, SafetyState.STAND_UP, "auto stand-up")
    assert tr.time == pytest.approx(0.1, abs=CONTROL_DT + 1e-12)
    k0 = d.k
    q0, q1 = LYING_JOINT_POSITIONS, DEFAULT_JOINT_POSITIONS
    seen = {}
    while d.sm.state is SafetyState.STAND_UP:
        cmd, _ = d.step()
        seen[d.k - k0] = cmd
    # T = 1.0 s = 500 ticks: quarter / half / three quarters of the way.
    np.testing.assert_allclose(seen[125].q, q0 + 0.15625 * (q1 - q0), atol=1e-9)
    np.testing.assert_allclose(seen[250].q, 0.5 * (q0 + q1), atol=1e-9)
    np.testing.assert_allclose(seen[375].q, q0 + 0.84375 * (q1 - q0), atol=1e-9)
    for c in (seen[125], seen[250]):
        np.testing.assert_array_equal(c.kp, np.full(12, 50.0))
        np.testing.assert_array_equal(c.kd, np.full(12, 3.0))
        np.testing.assert_array_equal(c.tau, np.zeros(12))
    assert d.sm.state is SafetyState.HOLD
    assert d.k - k0 == 500
    np.testing.assert_array_equal(seen[500].q, DEFAULT_JOINT_POSITIONS)
    # HOLD waits for inputs: no MPC / policy -> stays standing well past hold_duration_s.
    d.q = DEFAULT_JOINT_POSITIONS
    for _ in range(300):
        cmd, _ = d.step()
    assert d.sm.state is SafetyState.HOLD
    cmd = d.run_until(SafetyState.LOCOMOTION, with_mpc=True, with_policy=True)
    assert d.sm.transitions[-1].reason == "auto locomotion: inputs fresh"
    np.testing.assert_array_equal(cmd.q, ACTION)
    np.testing.assert_array_equal(cmd.tau, TAU_FF)
    np.testing.assert_array_equal(cmd.kp, np.full(12, 28.0))
    np.testing.assert_array_equal(cmd.kd, np.full(12, 1.0))
    states = [(t.from_state, t.to_state) for t in d.sm.transitions]
    assert states == [
        (SafetyState.PASSIVE, SafetyState.STAND_UP),
        (SafetyState.STAND_UP, SafetyState.HOLD),
        (SafetyState.HOLD, SafetyState.LOCOMOTION),
    ]
    assert all(isinstance(t, Transition) and isinstance(t.reason, str) and t.reason for t in d.sm.transitions)
    assert len(d.sm.pop_transitions()) == 3 and d.sm.pop_transitions() == []


def test_stand_up_starts_from_the_measured_pose():
    d = Driver()
    d.q = LYING_JOINT_POSITIONS + 0.1
    d.run_until(SafetyState.STAND_UP)
    k0 = d.k
    while d.k - k0 < 250:
        cmd, _ = d.step()
    np.testing.assert_allclose(cmd.q, 0.5 * (LYING_JOINT_POSITIONS + 0.1 + DEFAULT_JOINT_POSITIONS), atol=1e-9)


def test_damping_on_stale_mpc_after_the_configured_age():
    d = Driver(max_mpc_age_ticks=5)
    d.to_locomotion()
    last_mpc_tick = d.k - 1  # Driver feeds the MPC output of the previous tick
    for i in range(1, 20):
        d.step(with_mpc=False, with_policy=True)
        age = d.k - last_mpc_tick
        if age <= 5:
            assert d.sm.state is SafetyState.LOCOMOTION, f"age {age}"
        else:
            break
    assert d.sm.state is SafetyState.DAMPING
    assert d.k - last_mpc_tick == 6
    tr = d.sm.transitions[-1]
    assert tr.from_state is SafetyState.LOCOMOTION and "MPC output stale: age 6 ticks > 5" in tr.reason
    cmd, _ = d.step(with_mpc=True, with_policy=True)
    assert d.sm.state is SafetyState.DAMPING  # latched, fresh inputs do not restart it
    _damping_ok(cmd)


def test_damping_on_stale_policy_but_not_for_mpc_pd():
    d = Driver(max_policy_age_ticks=15)
    d.to_locomotion()
    for _ in range(30):
        d.step(with_mpc=True, with_policy=False)
    assert d.sm.state is SafetyState.DAMPING
    assert "policy action stale" in d.sm.transitions[-1].reason

    d = Driver(controller="mpc_pd")
    cmd = d.to_locomotion()
    np.testing.assert_array_equal(cmd.q, Q_REF)
    np.testing.assert_array_equal(cmd.tau, TAU_FF)
    for _ in range(100):  # no policy any more: irrelevant for mpc_pd
        cmd, _ = d.step(with_mpc=True)
    assert d.sm.state is SafetyState.LOCOMOTION
    assert d.sm.policy_age_ticks() > 15


def test_mpc_pd_reaches_locomotion_without_policy():
    d = Driver(controller="mpc_pd")
    d.run_until(SafetyState.HOLD)
    d.run_until(SafetyState.LOCOMOTION, with_mpc=True)


def test_mpc_pd_command_carries_the_mpc_dq_ref():
    d = Driver(controller="mpc_pd")
    d.to_locomotion()
    dq_ref = np.linspace(-1.0, 1.0, 12)
    d.k += 1
    assert d.sm.on_lowstate(low(d.k, q=DEFAULT_JOINT_POSITIONS))
    assert d.sm.on_mpc_output(mpc(d.k, dq_ref=dq_ref))
    cmd = d.sm.tick(d.k * CONTROL_DT)
    np.testing.assert_array_equal(cmd.dq, dq_ref)
    np.testing.assert_allclose(cmd.tau, TAU_FF + 2.0 * dq_ref, atol=1e-12)
    # A non-finite dq_ref makes the whole MPC output invalid (rejected, counted).
    bad = dq_ref.copy()
    bad[0] = np.inf
    assert not d.sm.on_mpc_output(mpc(d.k + 1, dq_ref=bad))


def test_baseline_without_mpc_requirement():
    d = Driver(controller="baseline", mpc_required_for_baseline=False)
    d.run_until(SafetyState.HOLD)
    cmd = d.run_until(SafetyState.LOCOMOTION, with_policy=True)
    np.testing.assert_array_equal(cmd.tau, np.zeros(12))
    np.testing.assert_array_equal(cmd.q, ACTION)
    # With the default (MPC required) the baseline waits in HOLD without an MPC output.
    d = Driver(controller="baseline")
    d.run_until(SafetyState.HOLD)
    for _ in range(300):
        d.step(with_policy=True)
    assert d.sm.state is SafetyState.HOLD


def test_damping_on_nan_lowstate():
    d = Driver()
    d.to_locomotion()
    bad = low(d.k + 1, DEFAULT_JOINT_POSITIONS)
    bad.q = bad.q.copy()
    bad.q[4] = np.nan
    d.k += 1
    assert not d.sm.on_lowstate(bad)
    cmd = d.sm.tick(d.k * CONTROL_DT)
    assert d.sm.state is SafetyState.DAMPING
    assert "invalid input" in d.sm.transitions[-1].reason and "q holds NaN/inf" in d.sm.transitions[-1].reason
    _damping_ok(cmd)
    assert np.isfinite(cmd.q).all()
    assert d.sm.rejection_counts["lowstate.non_finite"] == 1


@pytest.mark.parametrize("field", ["action", "tau_ff", "quaternion"])
def test_damping_on_nan_in_any_input(field):
    d = Driver()
    d.to_locomotion()
    k = d.k + 1
    if field == "action":
        assert not d.sm.on_policy_action(pol(k, action=np.full(12, np.inf)))
    elif field == "tau_ff":
        t = TAU_FF.copy()
        t[0] = np.nan
        assert not d.sm.on_mpc_output(mpc(k, tau_ff=t))
    else:
        assert not d.sm.on_lowstate(low(k, DEFAULT_JOINT_POSITIONS, quat=[np.nan, 0, 0, 0]))
    d.sm.tick(k * CONTROL_DT)
    assert d.sm.state is SafetyState.DAMPING


def test_nan_in_passive_is_rejected_but_does_not_latch_damping():
    d = Driver(auto_stand_up=False)
    d.step()
    bad = low(5, quat=[np.nan, 0, 0, 0])
    assert not d.sm.on_lowstate(bad)
    d.sm.tick(0.01)
    assert d.sm.state is SafetyState.PASSIVE


def test_damping_on_fall_by_tilt():
    d = Driver()
    d.to_locomotion()
    roll = math.radians(70.0)  # projected gravity z = -cos 70 = -0.34 > -0.5
    quat = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
    d.step(with_mpc=True, with_policy=True, lowstate=low(d.k + 1, DEFAULT_JOINT_POSITIONS, quat=quat))
    assert d.sm.state is SafetyState.DAMPING
    assert d.sm.transitions[-1].reason.startswith("fall: projected gravity z -0.342")


def test_no_fall_at_moderate_tilt():
    d = Driver()
    d.to_locomotion()
    roll = math.radians(45.0)
    quat = [math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0]
    d.step(with_mpc=True, with_policy=True, lowstate=low(d.k + 1, DEFAULT_JOINT_POSITIONS, quat=quat))
    assert d.sm.state is SafetyState.LOCOMOTION


def test_damping_on_fall_by_height():
    d = Driver()
    d.to_locomotion()
    d.step(with_mpc=True, with_policy=True, height=0.10)
    assert d.sm.state is SafetyState.DAMPING
    assert "fall: base height 0.100 m < 0.15 m" in d.sm.transitions[-1].reason


def test_low_height_during_stand_up_is_not_a_fall():
    d = Driver()
    d.run_until(SafetyState.STAND_UP)
    for _ in range(100):
        d.step(height=0.08)
    assert d.sm.state is SafetyState.STAND_UP


def test_damping_on_stale_lowstate():
    d = Driver()
    d.to_locomotion()
    d.sm.tick(d.k * CONTROL_DT + 0.05)  # no LowState for 50 ms
    assert d.sm.state is SafetyState.DAMPING
    assert "LowState stale" in d.sm.transitions[-1].reason


def test_wrong_sizes_and_types_are_rejected_without_raising():
    d = Driver(auto_stand_up=False)
    d.step()
    sm = d.sm
    assert not sm.on_lowstate(low(1, q=np.zeros(11)))
    assert not sm.on_lowstate(low(2, gyroscope=np.zeros((3, 1))))
    assert not sm.on_lowstate(low(3, foot_force=np.zeros(5)))
    assert not sm.on_lowstate(low(4, accelerometer=None))
    assert not sm.on_lowstate(low(5, q="twelve joints"))
    assert not sm.on_mpc_output(mpc(1, tau_ff=np.zeros(13)))
    assert not sm.on_mpc_output(mpc(2, contact=[1.0, 1.0]))
    assert not sm.on_policy_action(pol(1, action=[0.0] * 3))
    assert not sm.on_policy_action(pol(2, action=[[1, 2], [3]]))  # ragged
    assert not sm.on_policy_action(object())
    assert not sm.on_lowstate(None)
    assert not sm.on_mpc_output({"tick": 1})
    assert sm.rejection_counts["lowstate.bad_size"] == 3
    assert sm.rejection_counts["lowstate.missing"] == 1
    assert sm.rejection_counts["lowstate.bad_type"] == 1
    assert sm.rejection_counts["mpc_output.bad_size"] == 2
    assert sm.rejection_counts["policy_action.bad_size"] == 1
    assert sm.rejection_counts["policy_action.bad_type"] == 1
    assert sm.rejection_counts["policy_action.bad_tick"] == 1
    rej = sm.pop_rejections()
    assert len(rej) == 12
    assert rej[0].source == "lowstate" and rej[0].kind == "bad_size" and "q has shape (11,)" in rej[0].reason
    assert sm.state is SafetyState.PASSIVE
    sm.tick(0.01)
    assert sm.state is SafetyState.PASSIVE


def test_wrong_size_in_locomotion_goes_to_damping():
    d = Driver()
    d.to_locomotion()
    assert not d.sm.on_policy_action(pol(d.k + 1, action=np.zeros(11)))
    d.step(with_mpc=True)
    assert d.sm.state is SafetyState.DAMPING


def test_out_of_order_and_duplicate_ticks_are_rejected():
    d = Driver()
    d.to_locomotion()
    sm = d.sm
    last_pol = sm.policy.tick
    assert not sm.on_policy_action(pol(last_pol))  # duplicate
    assert not sm.on_policy_action(pol(last_pol - 3))  # older
    last_mpc = sm.mpc.tick
    assert not sm.on_mpc_output(mpc(last_mpc - 1))
    assert not sm.on_lowstate(low(d.k, DEFAULT_JOINT_POSITIONS))  # duplicate LowState
    assert not sm.on_lowstate(low(d.k - 10, DEFAULT_JOINT_POSITIONS))
    assert sm.rejection_counts["policy_action.duplicate"] == 1
    assert sm.rejection_counts["policy_action.out_of_order"] == 1
    assert sm.rejection_counts["mpc_output.out_of_order"] == 1
    assert sm.rejection_counts["lowstate.duplicate"] == 1
    assert sm.rejection_counts["lowstate.out_of_order"] == 1
    assert sm.policy.tick == last_pol and sm.current_tick == d.k
    # Default: not a fault.
    d.step(with_mpc=True, with_policy=True)
    assert sm.state is SafetyState.LOCOMOTION
    # Optional: treat them as faults.
    d2 = Driver(damp_on_out_of_order=True)
    d2.to_locomotion()
    d2.sm.on_policy_action(pol(d2.sm.policy.tick))
    d2.step(with_mpc=True, with_policy=True)
    assert d2.sm.state is SafetyState.DAMPING


def test_mpc_not_ready_is_rejected_quietly():
    d = Driver()
    d.run_until(SafetyState.HOLD)
    assert not d.sm.on_mpc_output(mpc(d.k, status=MPC_STATUS_NOT_READY))
    assert d.sm.rejection_counts["mpc_output.not_ready"] == 1
    d.step()
    assert d.sm.state is SafetyState.HOLD


def test_requests_manual_mode():
    d = Driver(auto_stand_up=False, auto_locomotion=False)
    for _ in range(200):
        d.step()
    assert d.sm.state is SafetyState.PASSIVE
    d.sm.request_stand_up()
    d.step()
    assert d.sm.state is SafetyState.STAND_UP and d.sm.transitions[-1].reason == "stand-up requested"
    d.run_until(SafetyState.HOLD)
    d.q = DEFAULT_JOINT_POSITIONS
    for _ in range(300):
        d.step(with_mpc=True, with_policy=True)
    assert d.sm.state is SafetyState.HOLD
    d.sm.request_locomotion()
    d.step(with_mpc=True, with_policy=True)
    assert d.sm.state is SafetyState.LOCOMOTION
    d.sm.request_stand_up()  # back to the default pose
    d.step(with_mpc=True, with_policy=True)
    assert d.sm.state is SafetyState.STAND_UP
    d.sm.request_damping("operator e-stop")
    cmd, _ = d.step()
    assert d.sm.state is SafetyState.DAMPING and d.sm.transitions[-1].reason == "operator e-stop"
    _damping_ok(cmd)
    d.sm.request_stand_up()  # ignored in DAMPING
    d.step()
    assert d.sm.state is SafetyState.DAMPING
    d.sm.request_reset()
    d.step()
    assert d.sm.state is SafetyState.PASSIVE and d.sm.transitions[-1].reason == "reset requested"


def test_stand_up_request_before_first_lowstate_is_kept():
    sm = SafetyStateMachine(SafetyConfig(auto_stand_up=False))
    sm.request_stand_up()
    sm.tick(0.0)
    assert sm.state is SafetyState.PASSIVE
    sm.on_lowstate(low(0))
    sm.tick(0.0)
    assert sm.state is SafetyState.STAND_UP


def test_locomotion_request_waits_for_inputs():
    d = Driver(auto_locomotion=False)
    d.run_until(SafetyState.HOLD)
    d.sm.request_locomotion()
    for _ in range(5):
        d.step()
    assert d.sm.state is SafetyState.HOLD
    d.run_until(SafetyState.LOCOMOTION, max_ticks=50, with_mpc=True, with_policy=True)


def test_tick_never_raises_on_bad_time_and_log_is_bounded():
    sm = SafetyStateMachine(SafetyConfig(transition_log_size=3))
    for t in (float("nan"), None, "x", float("inf")):
        cmd = sm.tick(t)
        assert sm.state is SafetyState.PASSIVE and cmd.kp.max() == 0.0
    assert sm.rejection_counts["tick.bad_time"] == 4
    for i in range(10):
        sm.request_damping(f"r{i}")
        sm.tick(i)
        sm.request_reset()
        sm.tick(i)
    assert len(sm.transitions) == 3


def test_fuzz_never_raises():
    rng = np.random.default_rng(0)
    junk = [None, 1, "a", object(), [], [np.nan] * 12, np.zeros((2, 6)), np.full(12, 1e308), {"a": 1}]
    sm = SafetyStateMachine(SafetyConfig(**FAST))
    for k in range(300):
        if rng.random() < 0.5:
            sm.on_lowstate(low(k, DEFAULT_JOINT_POSITIONS))
        else:
            sm.on_lowstate(low(k, junk[rng.integers(len(junk))]))
        sm.on_mpc_output(mpc(k, tau_ff=junk[rng.integers(len(junk))]))
        sm.on_policy_action(PolicyActionData(junk[rng.integers(len(junk))], 0.0, ACTION))
        sm.on_estimate(None if rng.random() < 0.1 else estimate(k))
        cmd = sm.tick(k * CONTROL_DT)
        assert np.isfinite(cmd.q).all() and np.isfinite(cmd.tau).all()


def test_e_stop_latches_until_rearmed_then_reset_starts_over():
    d = Driver(controller="mpc_pd")
    d.to_locomotion()
    d.sm.request_e_stop("e-stop (test)")
    cmd, _ = d.step(with_mpc=True)
    assert d.sm.state is SafetyState.DAMPING
    _damping_ok(cmd)
    assert d.sm.transitions[-1].reason == "e-stop (test)"
    # Latched: reset and stand-up are refused with the reason, and nothing moves.
    assert "e-stop latched" in d.sm.request_reset()
    assert "e-stop latched" in d.sm.request_stand_up()
    for _ in range(50):
        cmd, _ = d.step(with_mpc=True)
    assert d.sm.state is SafetyState.DAMPING
    _damping_ok(cmd)
    # Re-armed, the robot stays damped until a reset; the reset goes to PASSIVE.
    assert d.sm.rearm() is True and d.sm.rearm() is False
    d.step(with_mpc=True)
    assert d.sm.state is SafetyState.DAMPING
    assert d.sm.request_reset() is None
    d.step(with_mpc=True)
    assert d.sm.state is SafetyState.PASSIVE


def test_no_stand_up_from_a_stale_lowstate():
    """A LowState older than max_lowstate_age_s (the robot went silent) is nothing to stand up
    from: PASSIVE stays, and a stand-up request waits for a current one."""
    d = Driver(controller="mpc_pd", auto_stand_up=False)
    d.step()
    assert d.sm.request_stand_up() is None
    d.sm.tick(d.k * CONTROL_DT + 0.5)  # 0.5 s after the last LowState
    assert d.sm.state is SafetyState.PASSIVE
    d.step()  # a current LowState: the kept request goes through
    assert d.sm.state is SafetyState.STAND_UP


def test_a_joint_faster_than_its_limit_damps():
    d = Driver(controller="mpc_pd", max_joint_velocity=30.1)
    d.to_locomotion()
    dq = np.zeros(12)
    dq[4] = -31.0  # FL thigh, beyond the Go2's 30.1 rad/s
    cmd, _ = d.step(with_mpc=True, lowstate=low(d.k + 1, DEFAULT_JOINT_POSITIONS, dq=dq))
    assert d.sm.state is SafetyState.DAMPING
    assert "joint velocity 31.0 rad/s > 30.1 rad/s" in d.sm.transitions[-1].reason
    _damping_ok(cmd)


def test_a_late_policy_action_is_replaced_by_the_mpc_reference_until_the_hard_bound():
    d = Driver(policy_fallback_age_ticks=15, max_policy_age_ticks=40)
    d.to_locomotion()
    last_policy_tick = d.sm.policy.tick
    commands = []
    for _ in range(45):
        cmd, _ = d.step(with_mpc=True, with_policy=False)
        commands.append((d.k - last_policy_tick, cmd, d.sm.state))
    for age, cmd, state in commands:
        if age > 41:
            break
        if age <= 15:  # the policy's own action, as it came
            assert state is SafetyState.LOCOMOTION
            np.testing.assert_array_equal(cmd.q, ACTION)
        elif age <= 40:  # late: the MPC's q_ref, with the MPC's feed-forward, still walking
            assert state is SafetyState.LOCOMOTION, age
            np.testing.assert_array_equal(cmd.q, Q_REF)
            np.testing.assert_array_equal(cmd.tau, TAU_FF)
        else:
            assert state is SafetyState.DAMPING
    assert d.sm.policy_fallback_ticks == 40 - 15  # ages 16..40
    assert "policy action stale: age 41 ticks > 40" in d.sm.transitions[-1].reason


def test_a_fresh_policy_action_ends_the_fallback():
    d = Driver(policy_fallback_age_ticks=15, max_policy_age_ticks=40)
    d.to_locomotion()
    for _ in range(20):
        cmd, _ = d.step(with_mpc=True, with_policy=False)
    np.testing.assert_array_equal(cmd.q, Q_REF)
    fallback_ticks = d.sm.policy_fallback_ticks
    assert fallback_ticks > 0
    while d.k % 10 != 9:  # the next step delivers a policy action
        d.step(with_mpc=True, with_policy=False)
    cmd, _ = d.step(with_mpc=True, with_policy=True)
    np.testing.assert_array_equal(cmd.q, ACTION)
    assert d.sm.state is SafetyState.LOCOMOTION
    counted = d.sm.policy_fallback_ticks
    for _ in range(5):  # fresh again: no more fallback
        cmd, _ = d.step(with_mpc=True, with_policy=False)
        np.testing.assert_array_equal(cmd.q, ACTION)
    assert d.sm.policy_fallback_ticks == counted > fallback_ticks


def test_without_a_fresh_mpc_output_a_late_policy_action_damps_at_the_fallback_age():
    d = Driver(policy_fallback_age_ticks=15, max_policy_age_ticks=40, max_mpc_age_ticks=5)
    d.to_locomotion()
    for _ in range(3):  # the MPC is fresh, the policy goes silent
        d.step(with_mpc=True, with_policy=False)
    # Then both go silent: the MPC output goes stale first (age > 5) and damps.
    for _ in range(20):
        d.step(with_mpc=False, with_policy=False)
    assert d.sm.state is SafetyState.DAMPING
    assert "MPC output stale" in d.sm.transitions[-1].reason
    # The baselines that need no MPC output (mpc_required_for_baseline False) damp at 15.
    d = Driver(controller="baseline", policy_fallback_age_ticks=15, max_policy_age_ticks=40,
               mpc_required_for_baseline=False)
    d.to_locomotion()
    for _ in range(20):
        d.step(with_mpc=False, with_policy=False)
    assert d.sm.state is SafetyState.DAMPING
    assert "no fresh MPC output to fall back on" in d.sm.transitions[-1].reason


def test_the_fallback_age_cannot_exceed_the_hard_bound():
    with pytest.raises(ValueError, match="policy_fallback_age_ticks"):
        SafetyConfig(policy_fallback_age_ticks=30, max_policy_age_ticks=20)


def test_a_late_mpc_output_is_shifted_along_its_plan():
    sm = SafetyStateMachine(SafetyConfig(**FAST), LLCConfig(controller="mpc_pd"), mpc_latency_ticks=2)
    dq_ref = np.linspace(-1.0, 1.0, 12)
    assert sm.on_lowstate(low(10))
    # Stance legs FR and RL: FR's stance ends in 3 ms, RL's in 50 ms; FL and RR swing.
    assert sm.on_mpc_output(mpc(8, dq_ref=dq_ref, contact=np.array([1.0, 0.0, 0.0, 1.0]),
                                phase_time_left=np.array([0.003, 0.001, 0.2, 0.05])))
    tau, q, dq = sm.mpc_now()  # age 2: on time, as it came
    np.testing.assert_array_equal(q, Q_REF)
    np.testing.assert_array_equal(tau, TAU_FF)
    assert sm.mpc_shifted_ticks == 0
    assert sm.on_lowstate(low(12))  # age 4: 2 ticks (4 ms) late
    tau, q, dq = sm.mpc_now()
    np.testing.assert_allclose(q, Q_REF + 0.004 * dq_ref, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(dq, dq_ref)
    expected = TAU_FF.reshape(4, 3).copy()
    expected[0] = 0.0  # FR has lifted off by now; RL is still in stance; swing legs as planned
    np.testing.assert_array_equal(tau, expected.reshape(12))
    assert sm.mpc_shifted_ticks == 1
    # Without a latency given the outputs are used as they came.
    sm = SafetyStateMachine(SafetyConfig(**FAST), LLCConfig(controller="mpc_pd"))
    assert sm.on_lowstate(low(12)) and sm.on_mpc_output(mpc(4, dq_ref=dq_ref))
    np.testing.assert_array_equal(sm.mpc_now()[1], Q_REF)
