"""The shared timing rules (go2_common.timing)."""

from __future__ import annotations

import pytest


def test_a_restart_is_a_tick_two_seconds_behind():
    from go2_common.timing import RESTART_TICK_GAP, is_restart

    assert RESTART_TICK_GAP == 1000
    assert is_restart(0, 1001) and not is_restart(0, 1000) and not is_restart(5, 5)


def test_the_two_modes_spelled_out():
    import pytest

    from go2_common.timing import TimingPolicy

    lock, real = TimingPolicy("lockstep"), TimingPolicy("realtime")
    assert lock.waits_for_inputs and lock.inputs_wake and lock.feeds_due_inputs and lock.answers_on_arrival
    assert not (lock.newest_only or lock.counts_late or lock.estimate_first or lock.paced_by_wall_clock)
    assert real.newest_only and real.counts_late and real.estimate_first and real.paced_by_wall_clock
    assert not (real.waits_for_inputs or real.inputs_wake or real.feeds_due_inputs or real.answers_on_arrival)
    with pytest.raises(ValueError, match="lockstep, realtime"):
        TimingPolicy("fast")


def test_tick_sleeper_wakes_margin_ticks_before_the_next_action_tick():
    from go2_common.timing import TickSleeper

    sleeper = TickSleeper(period_ticks=10, margin_ticks=1.5, max_sleep_s=0.05)
    assert sleeper.sleep_s(0.0) == 0.0  # no estimate yet: stay awake
    sleeper.acted(0, 1.000)
    sleeper.acted(10, 1.020)  # 20 ms for 10 ticks: 2 ms per tick
    assert sleeper.wall_per_tick_s == pytest.approx(0.002)
    # Right after acting on tick 10: the next is tick 20, wake at 18.5 ticks -> 17 ms later.
    assert sleeper.sleep_s(1.020) == pytest.approx(0.017)
    sleeper.seen(14, 1.029)  # a message of tick 14 taken at 1.029: wake at 1.029 + 4.5 * 2 ms
    assert sleeper.sleep_s(1.030) == pytest.approx(0.008)
    assert sleeper.sleep_s(1.040) == 0.0  # past the wake-up time
    sleeper.acted(20, 1.044)  # 24 ms for 10 ticks: the estimate moves by a fifth
    assert sleeper.wall_per_tick_s == pytest.approx(0.8 * 0.002 + 0.2 * 0.0024)
    sleeper.acted(60, 2.0)  # a gap (stall, resync): not a sample
    assert sleeper.wall_per_tick_s == pytest.approx(0.8 * 0.002 + 0.2 * 0.0024)
    assert TickSleeper(10, max_sleep_s=0.004).sleep_s(0.0) == 0.0
    capped = TickSleeper(10, max_sleep_s=0.004)
    capped.acted(0, 0.0)
    capped.acted(10, 0.02)
    assert capped.sleep_s(0.02) == 0.004
    with pytest.raises(ValueError):
        TickSleeper(0)


def test_only_realtime_sleeps_between_ticks():
    from go2_common.timing import TimingPolicy

    assert TimingPolicy("realtime").sleeps_between_ticks and not TimingPolicy("lockstep").sleeps_between_ticks
