"""The MPC's external-force observer: momentum balance and low-pass filter, by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ccmpc_node.config import ExternalForceConfig
from ccmpc_node.disturbance import ExternalForceObserver
from ccmpc_node.errors import CcmpcConfigError


def test_a_constant_residual_is_reached_with_the_filter_time_constant():
    # m a - sum f = 15 kg * 2 m/s^2 - 10 N = 20 N along x; along y, 15 * -1 - (-5) = -10 N.
    obs = ExternalForceObserver(ExternalForceConfig(time_constant_s=0.5), mass=15.0)
    dt = 0.002
    v = np.zeros(3)
    applied = np.array([10.0, -5.0, 147.0])
    obs.update(0.0, v, None)
    steps = int(0.5 / dt)  # one time constant
    for k in range(1, steps + 1):
        v = v + np.array([2.0, -1.0, 0.3]) * dt
        est = obs.update(k * dt, v, applied)
    alpha = dt / (0.5 + dt)
    fraction = 1.0 - (1.0 - alpha) ** steps   # discrete first-order lag after `steps` ticks
    np.testing.assert_allclose(est[:2], np.array([20.0, -10.0]) * fraction, rtol=1e-9)
    assert math.isclose(fraction, 1 - math.exp(-1), rel_tol=0.01) and est[2] == 0.0


def test_clip_gaps_and_reset():
    obs = ExternalForceObserver(ExternalForceConfig(max_force_n=30.0, time_constant_s=0.01), 15.0)
    obs.update(0.0, np.zeros(3), None)
    for k in range(1, 200):
        est = obs.update(k * 0.002, np.array([k * 0.002 * 10.0, 0.0, 0.0]), np.zeros(3))  # 150 N
    assert np.linalg.norm(est) == pytest.approx(30.0)
    before = est.copy()
    after = obs.update(10.0, np.array([99.0, 0, 0]), np.zeros(3))  # a 9.6 s gap: no update
    np.testing.assert_array_equal(after, before)
    obs.reset()
    assert np.all(obs.estimate == 0.0)


@pytest.mark.parametrize("bad", [dict(time_constant_s=0.0), dict(max_force_n=-1.0),
                                 dict(max_tick_gap_s=math.inf), dict(enabled="yes")])
def test_config_rejects_bad_values(bad):
    with pytest.raises(CcmpcConfigError):
        ExternalForceConfig(**bad)


def test_the_ablation_file_turns_the_estimate_on_and_nothing_else():
    from pathlib import Path

    from go2_common.config import config_from_dict, load_ros_parameters, unflatten
    from ccmpc_node.config import CcmpcConfig

    path = Path(__file__).resolve().parents[3] / "src/ccmpc_node/config/ablations/external_force.yaml"
    params = load_ros_parameters(path, "ccmpc")
    nested = unflatten(params) if any("." in k for k in params) else params
    assert nested == {"external_force": {"enabled": True}}
    assert config_from_dict(CcmpcConfig, nested).external_force.enabled
    assert not CcmpcConfig().external_force.enabled  # the paper's MPC by default


def test_the_estimate_can_be_switched_while_the_controller_runs():
    from ccmpc_node.config import CcmpcConfig
    from ccmpc_node.controller import CcmpcController

    ctl = CcmpcController.from_model(CcmpcConfig())
    assert ctl.force_observer is None
    ctl.set_external_force_config(ExternalForceConfig(enabled=True, time_constant_s=0.2))
    assert ctl.force_observer is not None and ctl.force_observer.cfg.time_constant_s == 0.2
    ctl.force_observer.estimate[:] = [10.0, 0.0, 0.0]
    ctl.set_external_force_config(ExternalForceConfig(enabled=True, max_force_n=50.0))
    assert ctl.force_observer.cfg.max_force_n == 50.0 and ctl.force_observer.estimate[0] == 10.0  # kept
    ctl.set_external_force_config(ExternalForceConfig(enabled=False))
    assert ctl.force_observer is None and not ctl.cfg.external_force.enabled
