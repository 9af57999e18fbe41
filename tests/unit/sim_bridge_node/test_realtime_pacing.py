"""Realtime pacing of the bridge (``next_realtime_deadline``): hand-worked schedules."""

from __future__ import annotations

import pytest

from sim_bridge_node.node import next_realtime_deadline

PERIOD = 0.002  # s, one 500 Hz tick


def test_on_time_and_slightly_late_steps_keep_the_schedule():
    # On time: the next deadline is one period on, nothing lost.
    assert next_realtime_deadline(10.0, 10.0005, PERIOD, 5) == (pytest.approx(10.002), 0)
    # 4.5 ticks behind (9 ms after the next deadline) is within the 5-tick lag: keep the
    # schedule, i.e. the steps that follow run back-to-back until they are on time again.
    deadline, lost = next_realtime_deadline(10.0, 10.011, PERIOD, 5)
    assert deadline == pytest.approx(10.002) and lost == 0


def test_a_long_hold_up_gives_the_lost_time_up_instead_of_fast_forwarding():
    # The bridge was held up 333 ms (a blocked DDS write, as measured at start-up): the
    # next deadline would have been 10.002; now is 10.335, i.e. 333 ms = 166.5 periods
    # behind it.  Pacing restarts from now; 166 whole periods are given up.
    deadline, lost = next_realtime_deadline(10.0, 10.335, PERIOD, 5)
    assert deadline == pytest.approx(10.335) and lost == 166
    # Just over the lag (5.5 periods behind): resync, 5 periods lost.
    deadline, lost = next_realtime_deadline(10.0, 10.002 + 5.5 * PERIOD, PERIOD, 5)
    assert deadline == pytest.approx(10.013) and lost == 5


def test_max_lag_is_in_periods_of_the_real_time_factor():
    # At half speed a period is 4 ms: 15 ms behind is 3.75 periods, inside a 5-period lag.
    assert next_realtime_deadline(0.0, 0.004 + 0.015, 0.004, 5) == (pytest.approx(0.004), 0)
