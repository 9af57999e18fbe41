"""Configuration dataclasses: defaults, validation, YAML-style round trip."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common.config import ConfigError, config_from_dict, flatten, unflatten

from ccmpc_node.config import CcmpcConfig, ChanceConfig, MpcConfig, RobotParams
from ccmpc_node.errors import CcmpcConfigError, RobotModelError


def test_defaults_match_the_design():
    cfg = CcmpcConfig()
    assert cfg.mpc.horizon == 10 and cfg.mpc.dt == 0.02
    assert cfg.gait.cycle_time == 0.4 and cfg.gait.duty_factor == 0.5
    assert cfg.gait.phase_offsets == (0.0, 0.5, 0.5, 0.0)
    assert cfg.footholds.swing_apex_height == 0.08
    assert cfg.chance.alpha == 0.95 and cfg.chance.sigma_multiplier == 3.0
    # Max uncertainties taken as 3 sigma (the original CCMPC): payload 15 kg -> sigma 5 kg,
    # feet 0.36 m -> 0.12 m (variances 25 and 0.0144, as in its controller_configs.py).
    st = cfg.chance.sigma_theta_diag()
    assert st.shape == (16,) and abs(st[3] - 25.0) < 1e-12 and abs(st[4] - 0.0144) < 1e-12
    # The original's weights and R, with the Go2 attitude weights and friction 0.6.
    assert cfg.mpc.friction_coefficient == 0.6 and cfg.mpc.force_weight == 1e-6
    assert cfg.mpc.state_weights[:12] == (2.0, 2.0, 10.0, 0.0, 0.0, 500.0, 0.1, 0.1, 1.0, 20.0, 5.0, 1e-6)
    assert cfg.command_limits.vx == (-0.5, 1.0)


def test_round_trip_through_flat_ros_parameters():
    cfg = CcmpcConfig()
    cfg.mpc.f_max = 120.0
    cfg.chance.chance_constrained = False
    flat = flatten(cfg)
    assert flat["mpc.f_max"] == 120.0 and isinstance(flat["mpc.state_weights"], list)
    back = config_from_dict(CcmpcConfig, unflatten(flat))
    assert back == cfg


def test_invalid_values_are_rejected():
    with pytest.raises(CcmpcConfigError):
        MpcConfig(f_min=10.0, f_max=5.0)
    with pytest.raises(CcmpcConfigError):
        ChanceConfig(alpha=1.0)
    with pytest.raises(CcmpcConfigError):
        MpcConfig(state_weights=(1.0,) * 12)
    with pytest.raises(ConfigError):
        config_from_dict(CcmpcConfig, {"mpc": {"horizn": 10}})
    with pytest.raises(ConfigError):
        config_from_dict(CcmpcConfig, {"mpc": {"discretization": "rk4"}})
    with pytest.raises(RobotModelError):
        RobotParams(mass=-1.0, inertia_body=np.eye(3))
    with pytest.raises(RobotModelError):
        RobotParams(mass=1.0, inertia_body=-np.eye(3))
