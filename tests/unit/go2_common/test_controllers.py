"""The controller registry (go2_common.controllers) and its users agree."""

from __future__ import annotations

import pytest

from go2_common import controllers


def test_the_registry_defines_the_llc_inputs_of_each_controller():
    assert controllers.CONTROLLERS == ("ours", "baseline", "baseline_dr", "mpc_pd", "ours_fe")
    assert controllers.LLC_VARIANTS == ("ours", "baseline", "baseline_dr", "mpc_pd")
    assert controllers.POLICY_CONTROLLERS == ("ours", "baseline", "baseline_dr")
    assert [c for c in controllers.CONTROLLERS if controllers.spec(c).feedforward] == ["ours", "mpc_pd", "ours_fe"]
    assert controllers.LABELS["baseline_dr"] == "Baseline-DR"
    fe = controllers.spec("ours_fe")
    assert fe.variant == "ours" and dict(fe.ccmpc_overrides) == {"external_force.enabled": True}
    assert controllers.spec("ours").variant == "ours" and controllers.spec("ours").ccmpc_overrides == ()
    with pytest.raises(ValueError, match="unknown controller 'pd'; known: ours, baseline"):
        controllers.spec("pd")


def test_the_llc_and_the_training_env_read_the_registry():
    from policy_node.env import METHODS, EnvConfig
    from state_estimator_node.config import CONTROLLER_VARIANTS
    from state_estimator_node.llc import variant_needs_policy, variant_uses_mpc

    assert CONTROLLER_VARIANTS == controllers.LLC_VARIANTS and METHODS == controllers.POLICY_CONTROLLERS
    assert [variant_needs_policy(c) for c in controllers.LLC_VARIANTS] == [True, True, True, False]
    assert [variant_uses_mpc(c) for c in controllers.LLC_VARIANTS] == [True, False, False, True]
    assert EnvConfig(method="ours").feedforward and not EnvConfig(method="baseline").feedforward


def test_a_variant_controller_runs_its_base_policy_and_llc_with_its_ccmpc_overrides(tmp_path):
    """bringup --controller ours_fe: the ours LLC, the ours policy, external_force.enabled on the CCMPC."""
    import json
    import zipfile

    from go2_bringup import cli

    policy = tmp_path / "ours.pt"
    with zipfile.ZipFile(policy, "w") as z:
        z.writestr("p/extra/policy_meta.json", json.dumps({"method": "ours"}))
    assert cli.policy_file_problem(policy, "ours_fe") is None
    args = cli.parse_args(["--controller", "ours_fe", "--policy", str(policy)])
    specs = {s.name: s for s in cli._node_specs(args, "ours_fe")}
    assert specs["estimator"].params["llc.controller"] == "ours"
    assert specs["ccmpc"].params["external_force.enabled"] is True
    assert specs["policy"].params["policy_path"] == str(policy.resolve())
    plain = {s.name: s for s in cli._node_specs(cli.parse_args(
        ["--controller", "ours", "--policy", str(policy)]), "ours")}
    assert "external_force.enabled" not in plain["ccmpc"].params
