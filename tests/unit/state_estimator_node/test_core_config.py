"""ControlCore end to end (estimator + safety + LLC) and the YAML configuration."""

from __future__ import annotations

import math

import textwrap

import numpy as np
import pytest

from go2_common.config import ConfigError, flatten
from go2_common.constants import CONTROL_DT, DEFAULT_JOINT_POSITIONS, LYING_JOINT_POSITIONS
from go2_common.types import MOTOR_MODE_SERVO, LowStateData, MpcOutputData, PolicyActionData

from state_estimator_node.config import (
    KalmanConfig,
    LLCConfig,
    SafetyConfig,
    StateEstimatorConfig,
    load_state_estimator_config,
)
from state_estimator_node.core import ControlCore
from state_estimator_node.safety import SafetyState

ACTION = DEFAULT_JOINT_POSITIONS + 0.02
TAU_FF = np.linspace(-2.0, 2.0, 12)


def low(k, q=DEFAULT_JOINT_POSITIONS, quat=(1.0, 0.0, 0.0, 0.0)):
    return LowStateData(
        tick=k,
        stamp=k * CONTROL_DT,
        q=np.array(q, dtype=float),
        dq=np.zeros(12),
        quaternion=np.array(quat),
        gyroscope=np.zeros(3),
        accelerometer=np.array([0.0, 0.0, 9.81]),
        foot_force=np.full(4, 40.0),
    )


def core_in_locomotion(**safety):
    params = dict(passive_duration_s=0.02, stand_up_duration_s=0.2, hold_duration_s=0.02)
    params.update(safety)
    core = ControlCore(StateEstimatorConfig(safety=SafetyConfig(**params)))
    for k in range(400):
        core.on_mpc_output(
            MpcOutputData(
                k,
                k * CONTROL_DT,
                TAU_FF,
                DEFAULT_JOINT_POSITIONS,
                contact=np.array([1.0, 0, 0, 1.0]),
                phase_time_left=np.full(4, 0.1),
            )
        )
        if k % 10 == 0:
            core.on_policy_action(PolicyActionData(k, k * CONTROL_DT, ACTION))
        out = core.control_tick(low(k, LYING_JOINT_POSITIONS if k < 20 else DEFAULT_JOINT_POSITIONS))
        if out.state is SafetyState.LOCOMOTION:
            return core, k
    raise AssertionError(f"no LOCOMOTION, state {core.state}")


def test_sequence_to_locomotion_and_command():
    core, k = core_in_locomotion()
    out = core.control_tick(low(k + 1))
    assert out.lowstate_accepted and out.state is SafetyState.LOCOMOTION
    assert out.command.tick == k + 1
    np.testing.assert_array_equal(out.command.mode, np.full(12, MOTOR_MODE_SERVO))
    np.testing.assert_array_equal(out.command.q, ACTION)
    np.testing.assert_array_equal(out.command.tau, TAU_FF)
    est = out.estimate
    assert est.tick == k + 1
    assert est.position[2] == pytest.approx(0.3333, abs=2e-3)
    # The fresh MPC schedule (FR, RL stance) is blended with the forces (all 40 N):
    # scheduled-swing feet get 0.5 * 0 + 0.5 * 1; stance feet 0.5 * ramp(phase) + 0.5.
    assert est.contact_probability[1] == pytest.approx(0.5) and est.contact_probability[2] == pytest.approx(0.5)
    assert est.contact_probability[0] == pytest.approx(1.0) and est.contact_probability[3] == pytest.approx(1.0)


def test_the_estimate_carries_the_start_of_locomotion_from_the_next_tick():
    """NaN before LOCOMOTION; from the tick after the transition (tick k, t = k x 2 ms) on,
    the estimate says k x 2 ms; after a damp, NaN again."""
    core, k = core_in_locomotion()
    assert core.safety.transitions[-1].time == pytest.approx(k * CONTROL_DT)
    for j in (1, 2, 50):
        est = core.control_tick(low(k + j)).estimate
        assert est.locomotion_since == pytest.approx(k * CONTROL_DT), j
    fresh, _ = core_in_locomotion()
    fresh.safety.request_damping("test")
    fresh.control_tick(low(k + 1))
    assert math.isnan(fresh.control_tick(low(k + 2)).estimate.locomotion_since)


def test_the_estimates_before_locomotion_say_nan():
    core = ControlCore(StateEstimatorConfig(safety=SafetyConfig(passive_duration_s=0.02)))
    for k in range(30):
        est = core.control_tick(low(k, LYING_JOINT_POSITIONS)).estimate
        assert est is not None and math.isnan(est.locomotion_since), (k, core.state)


def test_rejected_lowstate_still_answers_its_tick_and_damps():
    core, k = core_in_locomotion()
    bad = low(k + 1)
    bad.q[0] = np.nan
    out = core.control_tick(bad)
    assert not out.lowstate_accepted and out.estimate is None
    assert out.command.tick == k + 1
    assert out.state is SafetyState.DAMPING
    np.testing.assert_array_equal(out.command.kp, np.zeros(12))


def test_collapse_detected_from_the_estimated_height():
    """Legs folding to the lying pose within 50 ms: DAMPING once the height is below 0.15 m."""
    core, k = core_in_locomotion()
    for i in range(1, 40):
        kk = k + i
        q = DEFAULT_JOINT_POSITIONS + (LYING_JOINT_POSITIONS - DEFAULT_JOINT_POSITIONS) * min(i / 25.0, 1.0)
        core.on_mpc_output(MpcOutputData(kk, kk * CONTROL_DT, TAU_FF, DEFAULT_JOINT_POSITIONS))
        core.on_policy_action(PolicyActionData(kk, kk * CONTROL_DT, ACTION))
        out = core.control_tick(low(kk, q))
        if out.state is SafetyState.DAMPING:
            break
    assert out.state is SafetyState.DAMPING
    assert "base height" in core.safety.transitions[-1].reason
    # The kinematic height (0.333 m -> 0.115 m over 25 ticks) crosses 0.15 m near i = 21;
    # the check uses it directly, without the filter's lag.
    assert 18 <= i <= 23
    assert out.estimate.base_height < 0.15


def test_estimator_divergence_goes_to_damping_and_recovers_the_estimate():
    core, k = core_in_locomotion()
    core.estimator.filter.kf.P[3, 3] = np.nan
    out = core.control_tick(low(k + 1))
    assert out.estimate is None and out.state is SafetyState.DAMPING
    assert "estimator diverged" in core.safety.transitions[-1].reason
    out = core.control_tick(low(k + 2))
    assert out.estimate is not None and np.isfinite(out.estimate.covariance_diagonal).all()


def test_filterpy_backend_runs_the_same_sequence():
    cfg = StateEstimatorConfig(kalman=KalmanConfig(backend="filterpy"), llc=LLCConfig(controller="mpc_pd"))
    core = ControlCore(cfg)
    ref = ControlCore(StateEstimatorConfig(llc=LLCConfig(controller="mpc_pd")))
    for k in range(50):
        for c in (core, ref):
            c.on_mpc_output(MpcOutputData(k, k * CONTROL_DT, TAU_FF, DEFAULT_JOINT_POSITIONS))
            out = c.control_tick(low(k, DEFAULT_JOINT_POSITIONS + 0.01 * np.sin(0.1 * k)))
        np.testing.assert_allclose(core.estimator.last_estimate.position, ref.estimator.last_estimate.position, atol=1e-12)
        np.testing.assert_allclose(
            core.estimator.last_estimate.linear_velocity_world, ref.estimator.last_estimate.linear_velocity_world, atol=1e-12
        )
    assert out.command is not None


def test_yaml_config_nested_and_flat(tmp_path):
    path = tmp_path / "state_estimator.yaml"
    path.write_text(
        textwrap.dedent(
            """
            state_estimator:
              ros__parameters:
                kalman:
                  process_noise_velocity: 0.02
                  backend: filterpy
                  initial_xy: [1.0, 2.0]
                llc:
                  controller: mpc_pd
                safety:
                  max_mpc_age_ticks: 7
                  stand_up_duration_s: 2
            """
        )
    )
    cfg = load_state_estimator_config(path)
    assert cfg.kalman.process_noise_velocity == 0.02 and cfg.kalman.backend == "filterpy"
    assert cfg.kalman.initial_xy == (1.0, 2.0)
    assert cfg.llc.controller == "mpc_pd" and cfg.llc.kp == 28.0
    assert cfg.safety.max_mpc_age_ticks == 7 and cfg.safety.stand_up_duration_s == 2.0
    assert cfg.contact.force_high_N == 30.0  # default kept
    flat = tmp_path / "flat.yaml"
    flat.write_text("state_estimator:\n  ros__parameters:\n    llc.controller: baseline_dr\n    contact.schedule_weight: 0.25\n")
    cfg = load_state_estimator_config(flat)
    assert cfg.llc.controller == "baseline_dr" and cfg.contact.schedule_weight == 0.25
    # Every field round-trips through flat ROS parameters.
    params = flatten(StateEstimatorConfig())
    assert params["llc.kp"] == 28.0 and params["kalman.initial_xy"] == [0.0, 0.0]


@pytest.mark.parametrize(
    "body",
    [
        "llc:\n      controller: fancy",
        "kalman:\n      bogus: 1",
        "safety:\n      max_mpc_age_ticks: 1.5",
        "kalman:\n      process_noise_foot: -1.0",
    ],
)
def test_yaml_config_errors(tmp_path, body):
    path = tmp_path / "bad.yaml"
    path.write_text("state_estimator:\n  ros__parameters:\n    " + body + "\n")
    with pytest.raises(ConfigError):
        load_state_estimator_config(path)
