"""Parsing /controller/status texts (go2_bringup.monitor.parse_status)."""

from __future__ import annotations

import pytest

pytest.importorskip("rclpy", reason="the monitor module imports rclpy (run via scripts/test.py)")

from go2_bringup.monitor import parse_status  # noqa: E402


def test_the_transition_time_in_the_text_wins_over_the_monitor_clock():
    # The monitor's newest ground truth (2.68 s) trails the transition (2.502 s).
    assert parse_status("LOCOMOTION: stand-up done (t=2.502 s)", 2.68) == ("LOCOMOTION", 2.502)


def test_a_status_without_time_gets_the_fallback():
    assert parse_status("DAMPING: stale MPC output", 7.5) == ("DAMPING", 7.5)
    # A reason that mentions a time elsewhere, or a malformed stamp, is not a stamp.
    assert parse_status("HOLD: held (t=1.0 s) then", 3.0) == ("HOLD", 3.0)
    assert parse_status("HOLD: x (t=nan s)", 3.0) == ("HOLD", 3.0)
    assert parse_status("HOLD: x (t=1.2.3 s)", 3.0) == ("HOLD", 3.0)
