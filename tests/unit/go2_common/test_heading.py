"""Heading hold (go2_common.heading) on hand-worked cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from go2_common.heading import (CommandRamp, CommandRampConfig, HeadingConfig, HeadingHold, LocomotionClock,
                                parse_controller_status, status_reason, wrap_angle, yaw_of_quaternion)


def test_no_correction_before_locomotion_and_at_the_anchor():
    hold = HeadingHold()
    np.testing.assert_array_equal(hold.update(0.0, 0.3, (0.5, 0.0, 0.0), locomotion=False), [0.5, 0.0, 0.0])
    assert not hold.active
    np.testing.assert_array_equal(hold.update(2.5, 0.3, (0.5, 0.0, 0.0), locomotion=True), [0.5, 0.0, 0.0])
    assert hold.target == pytest.approx(0.3)


def test_a_drift_is_turned_back_with_the_gain():
    hold = HeadingHold(HeadingConfig(gain=0.5, max_correction=0.5))
    hold.update(2.5, 0.0, (0.5, 0.0, 0.0), True)
    # 0.2 rad to the left of the target: 0.5 * -0.2 = -0.1 rad/s.
    assert hold.update(3.0, 0.2, (0.5, 0.0, 0.0), True)[2] == pytest.approx(-0.1)
    # A large error is clipped to max_correction.
    assert hold.update(3.5, -2.0, (0.5, 0.0, 0.0), True)[2] == pytest.approx(0.5)


def test_the_target_integrates_the_commanded_rate_and_wraps():
    hold = HeadingHold(HeadingConfig(gain=1.0, max_correction=10.0))
    hold.update(0.0, 3.0, (0.0, 0.0, 0.4), True)
    # 1 s at 0.4 rad/s: target 3.4 -> wrapped to 3.4 - 2 pi; the robot at 3.3 rad is
    # 0.1 rad behind: wz_eff = 0.4 + 0.1.
    out = hold.update(1.0, 3.3, (0.0, 0.0, 0.4), True)
    assert hold.target == pytest.approx(3.4 - 2 * math.pi)
    assert out[2] == pytest.approx(0.5)
    # Locomotion ends: released, and the next start anchors anew.
    hold.update(1.5, 1.0, (0.0, 0.0, 0.4), False)
    assert not hold.active


def test_disabled_passes_the_command_through():
    hold = HeadingHold(HeadingConfig(enabled=False))
    hold.update(0.0, 0.0, (0.5, 0.0, 0.0), True)
    assert hold.update(1.0, 1.0, (0.5, 0.0, 0.0), True)[2] == 0.0


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        HeadingConfig(gain=-1.0)
    with pytest.raises(ValueError):
        HeadingConfig(max_correction=math.nan)


def test_status_parsing_and_the_locomotion_clock():
    assert parse_controller_status("LOCOMOTION: stand-up done (t=2.500 s)") == ("LOCOMOTION", 2.5)
    assert parse_controller_status("DAMPING: fall detected") == ("DAMPING", None)
    assert parse_controller_status("HOLD: x (t=nan s)") == ("HOLD", None)
    assert status_reason("DAMPING: policy action stale: age 26 ticks > 25 (t=14.130 s)") == \
        "policy action stale: age 26 ticks > 25"
    clock = LocomotionClock()
    assert not clock(10.0)
    assert clock.set(2.5) and not clock.set(2.5)  # changed once, then the same start
    assert not clock(2.498) and clock(2.5) and clock(3.0)
    assert clock.set(math.nan)  # DAMPING: not in LOCOMOTION
    assert not clock(6.0) and clock.since is None


def test_yaw_and_wrap():
    a = math.radians(135.0)
    assert yaw_of_quaternion(math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)) == pytest.approx(a)
    assert wrap_angle(math.pi) == pytest.approx(-math.pi)
    assert wrap_angle(-3 * math.pi / 2) == pytest.approx(math.pi / 2)



def _ramp_series(ramp, command, times, locomotion=lambda t: True):
    return np.array([ramp.update(t, command, locomotion(t)) for t in times])


def test_the_ramp_starts_from_standing_at_the_configured_rates():
    ramp = CommandRamp(CommandRampConfig(enabled=True, linear_accel=1.0, yaw_accel=2.0))
    times = np.arange(0, 301) * 0.002  # 0 .. 0.6 s in 2 ms ticks
    out = _ramp_series(ramp, (0.5, -0.2, 0.3), times)
    # By hand: vx = min(t, 0.5), vy = max(-t, -0.2), wz = min(2 t, 0.3).
    expected = np.stack([np.minimum(times, 0.5), np.maximum(-times, -0.2), np.minimum(2 * times, 0.3)], axis=1)
    np.testing.assert_allclose(out, expected, atol=1e-12)


def test_outside_locomotion_the_command_is_zero_and_every_start_ramps_again():
    ramp = CommandRamp(CommandRampConfig(enabled=True))
    times = np.arange(0, 401) * 0.002  # 0 .. 0.8 s
    out = _ramp_series(ramp, (0.5, 0.0, 0.0), times, locomotion=lambda t: not 0.4 <= t < 0.5)
    assert out[times < 0.4][-1][0] == pytest.approx(0.398)  # 0.398 s of ramp at 1 m/s^2
    assert np.all(out[(times >= 0.4) & (times < 0.5)] == 0.0)
    # From t = 0.5 s again from zero: at 0.8 s, 0.3 s of ramp.
    assert out[-1][0] == pytest.approx(0.3)


def test_a_later_command_change_is_ramped_too_and_disabled_passes_through():
    ramp = CommandRamp(CommandRampConfig(enabled=True))
    for t in np.arange(0, 501) * 0.002:  # 1 s: at 0.5 m/s
        ramp.update(t, (0.5, 0.0, 0.0), True)
    after = [ramp.update(1.0 + k * 0.002, (-0.5, 0.0, 0.0), True)[0] for k in range(1, 6)]
    np.testing.assert_allclose(after, [0.498, 0.496, 0.494, 0.492, 0.490], atol=1e-12)
    off = CommandRamp(CommandRampConfig(enabled=False))
    assert off.update(0.0, (0.5, 0.1, 0.2), False).tolist() == [0.5, 0.1, 0.2]


@pytest.mark.parametrize("field, value", [("linear_accel", 0.0), ("yaw_accel", -1.0), ("linear_accel", math.inf)])
def test_bad_ramp_settings_are_refused(field, value):
    with pytest.raises(ValueError, match=f"command_ramp.{field}"):
        CommandRampConfig(**{field: value})
