"""The shared timing rules (go2_common.timing)."""

from __future__ import annotations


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

