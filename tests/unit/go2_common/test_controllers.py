"""The controller registry (go2_common.controllers) and its users agree."""

from __future__ import annotations

import pytest

from go2_common import controllers


def test_the_registry_defines_the_llc_inputs_of_each_controller():
    assert controllers.CONTROLLERS == ("ours", "baseline", "baseline_dr", "mpc_pd")
    assert controllers.POLICY_CONTROLLERS == ("ours", "baseline", "baseline_dr")
    assert [c for c in controllers.CONTROLLERS if controllers.spec(c).feedforward] == ["ours", "mpc_pd"]
    assert controllers.LABELS["baseline_dr"] == "Baseline-DR"
    with pytest.raises(ValueError, match="unknown controller 'pd'; known: ours, baseline"):
        controllers.spec("pd")


def test_the_llc_and_the_training_env_read_the_registry():
    from policy_node.env import METHODS, EnvConfig
    from state_estimator_node.config import CONTROLLER_VARIANTS
    from state_estimator_node.llc import variant_needs_policy, variant_uses_mpc

    assert CONTROLLER_VARIANTS == controllers.CONTROLLERS and METHODS == controllers.POLICY_CONTROLLERS
    assert [variant_needs_policy(c) for c in controllers.CONTROLLERS] == [True, True, True, False]
    assert [variant_uses_mpc(c) for c in controllers.CONTROLLERS] == [True, False, False, True]
    assert EnvConfig(method="ours").feedforward and not EnvConfig(method="baseline").feedforward
