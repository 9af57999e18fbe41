"""Ablation sweeps (go2_bringup.experiments.sweep): axes, the grid, the points' parameter files."""

from __future__ import annotations

import pytest
import yaml

from go2_bringup.experiments import sweep as S
from go2_common.config import load_ros_parameters


def test_an_axis_parses_yaml_values():
    axis = S.parse_axis("ccmpc.mpc.friction_coefficient=0.4, 0.6,1e-6")
    assert axis == S.SweepAxis("mpc.friction_coefficient", (0.4, 0.6, 1e-6))
    assert S.parse_axis("ccmpc.external_force.enabled=true,false").values == (True, False)
    # Commas inside brackets belong to a list value.
    assert S.parse_axis("ccmpc.mpc.state_weights=[1, 2],[3, 4]").values == ([1, 2], [3, 4])


@pytest.mark.parametrize("text, words", [
    ("ccmpc.mpc.friction_coefficient", "KEY=V1,V2"),
    ("ccmpc.mpc.friction_coefficient=", "KEY=V1,V2"),
    ("llc.kp=20,30", "only CCMPC parameters"),
    ("ccmpc=1", "only CCMPC parameters"),
    ("ccmpc.mpc.f_max=100,100", "given twice"),
])
def test_a_bad_axis_is_refused_with_the_reason(text, words):
    with pytest.raises(S.SweepError, match=words):
        S.parse_axis(text)


def test_the_grid_is_the_product_of_the_axes_in_order():
    points = S.grid([S.parse_axis("ccmpc.mpc.friction_coefficient=0.4,0.6"),
                     S.parse_axis("ccmpc.external_force.enabled=true,false")])
    assert [p.settings for p in points] == [
        (("mpc.friction_coefficient", 0.4), ("external_force.enabled", True)),
        (("mpc.friction_coefficient", 0.4), ("external_force.enabled", False)),
        (("mpc.friction_coefficient", 0.6), ("external_force.enabled", True)),
        (("mpc.friction_coefficient", 0.6), ("external_force.enabled", False))]
    assert points[0].name == "mpc.friction_coefficient=0.4__external_force.enabled=true"
    assert len({p.name for p in points}) == 4
    with pytest.raises(S.SweepError, match="swept twice"):
        S.grid([S.parse_axis("ccmpc.mpc.f_max=1,2"), S.parse_axis("ccmpc.mpc.f_max=3")])


def test_a_point_file_is_what_ros_gives_the_ccmpc_over_the_base_file(tmp_path):
    base = tmp_path / "base.yaml"
    base.write_text("/**/ccmpc:\n  ros__parameters:\n    external_force:\n      enabled: true\n"
                    "    mpc:\n      f_max: 120.0\n")
    point = S.grid([S.parse_axis("ccmpc.mpc.f_max=150.0"), S.parse_axis("ccmpc.mpc.friction_coefficient=0.5")])[0]
    path = S.write_point_params(point, tmp_path / point.name, base)
    params = load_ros_parameters(path, "ccmpc", "/go2")
    assert params == {"external_force": {"enabled": True}, "mpc": {"f_max": 150.0, "friction_coefficient": 0.5}} \
        or params == {"external_force.enabled": True, "mpc.f_max": 150.0, "mpc.friction_coefficient": 0.5}
    assert yaml.safe_load(path.read_text())  # a plain YAML file a user can read and rerun


def test_a_point_the_ccmpc_would_refuse_is_refused_before_any_trial(tmp_path):
    point = S.grid([S.parse_axis("ccmpc.mpc.no_such_weight=1")])[0]
    with pytest.raises(S.SweepError, match="no_such_weight"):
        S.write_point_params(point, tmp_path / point.name)
    point = S.grid([S.parse_axis("ccmpc.mpc.friction_coefficient=fast")])[0]
    with pytest.raises(S.SweepError, match="friction_coefficient"):
        S.write_point_params(point, tmp_path / point.name)
