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
    ("friction:mu=-1", "mu must be > 0"),
])
def test_bad_specs_are_clear_errors(spec, fragment):
    with pytest.raises(ScenarioError) as err:
        parse_scenario(spec)
    assert fragment in str(err.value)
