"""BridgeConfig's engine: the physics step it resolves to, and what each engine refuses."""

from __future__ import annotations

import pytest

from sim_bridge_node.config import BridgeConfig, physics_step_s, simulator_config


def test_physics_dt_0_is_the_engine_s_own_step():
    assert physics_step_s(BridgeConfig()) == 0.002  # MuJoCo, one physics step per tick
    assert physics_step_s(BridgeConfig(engine="pybullet")) == 0.001
    assert physics_step_s(BridgeConfig(physics_dt=0.001)) == 0.001
    assert simulator_config(BridgeConfig(engine="pybullet")).substeps == 2
    assert simulator_config(BridgeConfig()).substeps == 1


@pytest.mark.parametrize("changes, fragment", [
    ({"engine": "bullet"}, "engine must be one of mujoco, pybullet, got 'bullet'"),
    ({"engine": "pybullet", "physics_dt": 0.002}, "engine pybullet runs at physics_dt 0.001 s only"),
    ({"engine": "pybullet", "viewer": True}, "engine pybullet cannot do viewer (MuJoCo's live viewer)"),
    ({"engine": "pybullet", "render_path": "run.mp4"}, "cannot do render_path (MuJoCo's offscreen renderer)"),
    ({"physics_dt": 0.005}, "physics_dt must be 0.001 or 0.002 (0: the engine's)"),
])
def test_what_an_engine_cannot_do_is_refused_by_name(changes, fragment):
    with pytest.raises(ValueError, match=fragment.replace("(", r"\(").replace(")", r"\)")):
        BridgeConfig(**changes)
