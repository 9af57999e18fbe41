"""The shared timing rules (go2_common.timing)."""

from __future__ import annotations


def test_a_restart_is_a_tick_two_seconds_behind():
    from go2_common.timing import RESTART_TICK_GAP, is_restart

    assert RESTART_TICK_GAP == 1000
    assert is_restart(0, 1001) and not is_restart(0, 1000) and not is_restart(5, 5)
