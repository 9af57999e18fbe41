"""Teleop logic (go2_tools.teleop) with hand-computed values: key steps, clipping, the
acceleration limit, the gamepad's stick mapping."""

from __future__ import annotations

import pytest

from go2_tools.teleop import TeleopConfig, TeleopState, gamepad_target


def test_keys_step_the_target_and_clip_it():
    state = TeleopState(TeleopConfig(step=(0.1, 0.1, 0.2), max_velocity=(0.25, 0.5, 1.0)))
    for key in ("w", "UP", "w"):
        assert state.press(key)
    assert state.target == [0.25, 0.0, 0.0]  # 0.3 clipped to 0.25
    state.press("a")
    state.press("e")
    assert state.target == [0.25, 0.1, -0.2]
    assert not state.press("z")
    state.press(" ")
    assert state.target == [0.0, 0.0, 0.0]


def test_the_command_follows_the_target_within_the_acceleration_limit():
    state = TeleopState(TeleopConfig(accel=(0.5, 0.5, 1.0), rate_hz=20.0))
    state.target = [0.3, -0.1, 0.4]
    # 0.05 s steps: at most 0.025 m/s (vx, vy) and 0.05 rad/s (wz) each.
    assert state.advance(0.05) == pytest.approx([0.025, -0.025, 0.05])
    for _ in range(11):
        state.advance(0.05)
    assert state.command == pytest.approx([0.3, -0.1, 0.4])  # 12 steps: 0.3 m/s reached exactly
    state.target = [0.0, 0.0, 0.0]
    assert state.advance(0.05) == pytest.approx([0.275, -0.075, 0.35])


def test_gamepad_sticks_map_to_the_target_with_a_dead_zone():
    config = TeleopConfig(max_velocity=(1.0, 0.5, 1.0))
    # Left stick pushed up (evdev: ABS_Y -1) and a little right; right stick half left.
    assert gamepad_target({"ABS_Y": -1.0, "ABS_X": 0.5, "ABS_RX": -0.5}, config) == \
        pytest.approx([1.0, -0.25, 0.5])
    assert gamepad_target({"ABS_Y": 0.05, "ABS_X": -0.07}, config) == [0.0, 0.0, 0.0]
    with pytest.raises(ValueError):
        TeleopConfig(accel=(0.5, 0.0, 1.0))
