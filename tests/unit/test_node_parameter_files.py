"""Each node's YAML parameter file names only real config fields with valid values.

rclpy silently ignores parameters a node never declares, so a typo in a YAML
file would otherwise go unnoticed; here every key must map onto the node's
config dataclasses (go2_common.config rejects unknown keys and bad types).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from go2_common.config import config_from_dict, load_ros_parameters, unflatten

SRC = Path(__file__).resolve().parents[2] / "src"


def _split(params: dict, *classes) -> list:
    """Build each config class from the keys that belong to it; fail on leftovers."""
    nested = unflatten(params) if any("." in k for k in params) else dict(params)
    configs = []
    for cls in classes:
        names = {f.name for f in dataclasses.fields(cls)}
        configs.append(config_from_dict(cls, {k: v for k, v in nested.items() if k in names}))
        nested = {k: v for k, v in nested.items() if k not in names}
    assert not nested, f"keys that no config declares: {sorted(nested)}"
    return configs


def test_bridge_parameters():
    from sim_bridge_node.config import BridgeConfig

    params = load_ros_parameters(SRC / "sim_bridge_node/config/sim_bridge_node.yaml", "sim_bridge")
    (cfg,) = _split(params, BridgeConfig)
    assert cfg.mode == "lockstep"


def test_estimator_parameters():
    from state_estimator_node.config import StateEstimatorConfig, TimingConfig

    params = load_ros_parameters(SRC / "state_estimator_node/config/state_estimator_node.yaml",
                                 "state_estimator")
    timing, core = _split(params, TimingConfig, StateEstimatorConfig)
    assert timing.mpc_latency_ticks == 2 and core.llc.kp == 28.0 and core.llc.kd == 1.0


def test_ccmpc_parameters():
    from ccmpc_node.config import CcmpcConfig
    from ccmpc_node.node_config import CcmpcNodeConfig

    params = load_ros_parameters(SRC / "ccmpc_node/config/ccmpc_node.yaml", "ccmpc")
    node_cfg, cfg = _split(params, CcmpcNodeConfig, CcmpcConfig)
    assert cfg.mpc.horizon == 10 and cfg.mpc.dt == pytest.approx(0.02)
    # Online MPC and the offline reference dataset use the same parameters (paper, Sec. III-D).
    assert cfg == CcmpcConfig()
    assert cfg.gait.cycle_time == pytest.approx(0.4) and cfg.gait.duty_factor == pytest.approx(0.5)
