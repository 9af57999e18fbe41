"""--scenario SPEC parsing (go2_common.scenario)."""

from __future__ import annotations

import pytest

from go2_common.scenario import PayloadEvent, PushEvent, ScenarioError, parse_scenario


def test_default_is_flat():
    s = parse_scenario([])
    assert s.terrain == "flat" and s.pushes == () and s.payloads == () and s.friction is None


def test_combined_items_with_plus_and_repeated_options():
    s = parse_scenario(["uneven:h=0.04,seed=3+push:fx=50,t=5,dur=0.2", "payload:kg=10,y=0.07"])
    assert (s.terrain, s.uneven_height_m, s.uneven_seed) == ("uneven", 0.04, 3)
    assert s.pushes == (PushEvent((50.0, 0.0, 0.0), 5.0, 0.2),)
    assert s.payloads == (PayloadEvent(10.0, (0.0, 0.07, 0.0), 0.0),)
    assert "uneven ground (h 0.04 m, seed 3)" in s.describe()


def test_push_without_duration_is_continuous():
    assert parse_scenario("push:fy=20").pushes[0].duration_s is None


@pytest.mark.parametrize("spec, fragment", [
    ("hills:h=1", "unknown scenario kind 'hills'"),
    ("push:force=3", "expected key=value with key in"),
    ("slope:deg=abc", "deg='abc' is not a number"),
    ("uneven:h=0.05,seed=x", "seed='x' is not an integer"),
    ("slope:deg=60", "within (-45, 45)"),
    ("uneven:seed=1", "missing h"),
    ("flat+slope:deg=5", "only one terrain"),
    ("push:fx=1,dur=0", "dur must be > 0"),
    ("friction:mu=-1", "mu=-1 is outside [0, 5]"),
    ("friction:mu=0", "mu must be > 0"),
    # non-finite values, for every float key
    ("push:fx=nan", "fx='nan' is not a finite number"),
    ("push:fy=inf", "fy='inf' is not a finite number"),
    ("push:fz=-inf", "fz='-inf' is not a finite number"),
    ("push:fx=10,t=nan", "t='nan' is not a finite number"),
    ("push:fx=10,dur=inf", "dur='inf' is not a finite number"),
    ("payload:kg=nan", "kg='nan' is not a finite number"),
    ("payload:kg=1,x=nan", "x='nan' is not a finite number"),
    ("payload:kg=1,y=inf", "y='inf' is not a finite number"),
    ("payload:kg=1,z=nan", "z='nan' is not a finite number"),
    ("payload:kg=1,t=inf", "t='inf' is not a finite number"),
    ("uneven:h=nan", "h='nan' is not a finite number"),
    ("slope:deg=nan", "deg='nan' is not a finite number"),
    ("friction:mu=inf", "mu='inf' is not a finite number"),
    # negative where meaningless, and out of range
    ("push:fx=10,t=-1", "t=-1 is outside [0, inf]"),
    ("push:fx=10,dur=-1", "dur=-1 is outside [0, inf]"),
    ("push:fx=5000", "fx=5000 is outside [-1000, 1000]"),
    ("payload:kg=-1", "kg=-1 is outside [0, 50]"),
    ("payload:kg=80", "kg=80 is outside [0, 50]"),
    ("payload:kg=1,y=2", "y=2 is outside [-1, 1]"),
    ("payload:kg=1,t=-2", "t=-2 is outside [0, inf]"),
    ("uneven:h=-0.01", "h=-0.01 is outside [0, 0.3]"),
    ("uneven:h=0.01,seed=-3", "seed=-3 is outside [0, 4294967295]"),
    ("friction:mu=9", "mu=9 is outside [0, 5]"),
    ("start:yaw=200", "yaw=200 is outside [-180, 180]"),
    ("start:yaw=nan", "yaw='nan' is not a finite number"),
    ("start", "missing yaw"),
    ("motors:strength=0.2", "strength=0.2 is outside [0.5, 1.5]"),
    ("motors:strength=inf", "strength='inf' is not a finite number"),
    ("motors:damping=-0.1", "damping=-0.1 is outside [0, 10]"),
    ("motors", "give strength=.. and/or damping=.."),
])
def test_bad_specs_are_clear_errors(spec, fragment):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(spec)
    assert fragment in str(err.value)


def test_start_yaw_and_motor_strength():
    s = parse_scenario("start:yaw=-45+motors:strength=0.95")
    assert s.initial_yaw_deg == -45.0 and s.motor_strength == 0.95
    assert "start yaw -45 deg" in s.describe() and "motor strength x0.95" in s.describe()
    assert parse_scenario("flat").motor_strength == 1.0


def test_joint_damping_reaches_the_simulated_joints():
    from sim_bridge_node.config import BridgeConfig, simulator_config
    from sim_bridge_node.simulator import Go2Simulator

    s = parse_scenario("motors:damping=0.1")
    assert s.joint_damping == 0.1 and s.motor_strength == 1.0
    assert "joint damping 0.1 N m s/rad" in s.describe()
    assert parse_scenario("flat").joint_damping is None
    sim = Go2Simulator(simulator_config(BridgeConfig(scenario="motors:damping=0.1+friction:mu=0.6")))
    assert set(sim.model.dof_damping[6:]) == {0.1}
    default = Go2Simulator(simulator_config(BridgeConfig()))
    assert set(default.model.dof_damping[6:]) == {2.0}  # the MJCF's
