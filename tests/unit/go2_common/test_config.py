"""Typed config loading from ros__parameters YAML (go2_common.config)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pytest

from go2_common.config import (ConfigError, config_from_dict, flatten, load_config, load_ros_parameters,
                               node_key_matches, unflatten)


@dataclass
class _Inner:
    horizon: int = 10
    dt: float = 0.02


@dataclass
class _Outer:
    name: str = "ccmpc"
    mode: Literal["lockstep", "realtime"] = "lockstep"
    gains: tuple[float, float] = (28.0, 1.0)
    enabled: bool = True
    inner: _Inner = field(default_factory=_Inner)


def test_defaults_and_overrides():
    cfg = config_from_dict(_Outer, {"mode": "realtime", "inner": {"horizon": 12}})
    assert cfg.mode == "realtime"
    assert cfg.inner.horizon == 12 and cfg.inner.dt == 0.02
    assert cfg.gains == (28.0, 1.0)


def test_int_is_accepted_for_float_and_converted():
    cfg = config_from_dict(_Inner, {"dt": 1})
    assert isinstance(cfg.dt, float) and cfg.dt == 1.0


@pytest.mark.parametrize("values, fragment", [
    ({"horizn": 3}, "unknown parameter(s) horizn"),
    ({"horizon": 2.5}, "horizon: expected an integer"),
    ({"horizon": True}, "horizon: expected an integer"),
    ({"dt": "fast"}, "dt: expected a number"),
])
def test_bad_values_are_rejected_with_the_key(values, fragment):
    with pytest.raises(ConfigError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        config_from_dict(_Inner, values)


def test_literal_and_tuple_length_are_checked():
    with pytest.raises(ConfigError, match="mode: expected one of"):
        config_from_dict(_Outer, {"mode": "fast"})
    with pytest.raises(ConfigError, match="gains: expected 2 values, got 3"):
        config_from_dict(_Outer, {"gains": [1.0, 2.0, 3.0]})


def test_flatten_unflatten_roundtrip():
    cfg = _Outer(inner=_Inner(horizon=7))
    flat = flatten(cfg)
    assert flat["inner.horizon"] == 7 and flat["gains"] == [28.0, 1.0]
    assert config_from_dict(_Outer, unflatten(flat)) == cfg


def test_load_from_ros_parameters_yaml(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("ccmpc_node:\n  ros__parameters:\n    mode: realtime\n    inner:\n      dt: 0.01\n")
    cfg = load_config(_Outer, path, "ccmpc_node")
    assert cfg.mode == "realtime" and cfg.inner.dt == 0.01
    flat = tmp_path / "flat.yaml"
    flat.write_text("/**:\n  ros__parameters:\n    inner.horizon: 5\n")
    assert load_config(_Outer, flat, "any_node").inner.horizon == 5


def test_missing_node_and_broken_file_are_clear_errors(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("other:\n  ros__parameters: {}\n")
    with pytest.raises(ConfigError, match="no entry for node /ccmpc_node"):
        load_config(_Outer, path, "ccmpc_node")
    path.write_text("a: [unclosed\n")
    with pytest.raises(ConfigError, match="cannot read parameter file"):
        load_config(_Outer, path, "a")


@pytest.mark.parametrize("key, fqn, applies", [
    # rcl's rules, checked against rclpy by tests/nodes/test_namespaces.py
    ("ccmpc", "/ccmpc", True), ("ccmpc", "/go2/ccmpc", False), ("/ccmpc", "/go2/ccmpc", False),
    ("/**/ccmpc", "/ccmpc", True), ("/**/ccmpc", "/go2/ccmpc", True), ("/**/ccmpc", "/a/b/ccmpc", True),
    ("/*/ccmpc", "/go2/ccmpc", True), ("/*/ccmpc", "/ccmpc", False), ("/**", "/go2/policy", True),
    ("/go2/ccmpc", "/go2/ccmpc", True), ("/go2/ccmpc", "/go3/ccmpc", False), ("/**/ccmpc", "/go2/ccmpc2", False),
])
def test_node_keys_match_as_rcl_matches_them(key, fqn, applies):
    assert node_key_matches(key, fqn) is applies


def test_parameters_of_every_matching_key_merge_in_file_order(tmp_path):
    path = tmp_path / "params.yaml"
    path.write_text("/**:\n  ros__parameters:\n    mode: realtime\n    inner.horizon: 4\n"
                    "/**/ccmpc_node:\n  ros__parameters:\n    inner.horizon: 9\n"
                    "other:\n  ros__parameters:\n    mode: lockstep\n")
    assert load_ros_parameters(path, "ccmpc_node", "/go2") == {"mode": "realtime", "inner.horizon": 9}
