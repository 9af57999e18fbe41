"""go2_common.diagnostics: histogram percentiles against numpy's, key/value round trip."""

import numpy as np
import pytest

from go2_common.diagnostics import CycleTimeHistogram, StampWindow, diagnostic_array, parse_value


def test_histogram_percentiles_match_the_exact_ones_to_a_bin():
    rng = np.random.default_rng(3)
    cycles = rng.gamma(4.0, 0.3, size=5000)  # ms, a long tail like the MPC's
    hist = CycleTimeHistogram(bin_ms=0.01)
    for ms in cycles:
        hist.add(float(ms))
    for q in (50, 90, 99):
        # the value of rank ceil(q/100 n) in the sorted sample, rounded up to its bin edge
        exact = np.sort(cycles)[int(np.ceil(q / 100 * cycles.size)) - 1]
        assert hist.percentile(q) == pytest.approx(np.floor(exact / 0.01 + 1) * 0.01, abs=1e-9)


def test_histogram_hand_counted_and_edge_cases():
    hist = CycleTimeHistogram(bin_ms=0.5, max_ms=5.0)
    assert hist.percentile(50) is None
    for ms in (0.2, 0.7, 0.9, 1.2, 99.0, float("nan"), -1.0):  # NaN and negative ignored
        hist.add(ms)
    assert hist.total == 5
    assert hist.percentile(50) == 1.0  # 3rd of 5: 0.9 ms, bin [0.5, 1.0)
    assert hist.percentile(99) == 5.0  # 99 ms counts in the last bin
    with pytest.raises(ValueError):
        CycleTimeHistogram(bin_ms=0.0)


def test_values_round_trip_through_the_message():
    window = StampWindow()
    assert window.items() == {}
    for stamp in (0.002, 0.004, 19.998):
        window.add(stamp)
    values = {"solved": 12, "cycle_ms_p50": 0.73, **window.items()}
    msg = diagnostic_array("ccmpc", "ok", values)
    back = {kv.key: parse_value(kv.value) for kv in msg.status[0].values}
    assert back == {"solved": 12, "cycle_ms_p50": 0.73, "first_stamp": 0.002, "last_stamp": 19.998}
    assert parse_value("None") == "None" and parse_value("1e-05") == 1e-05


def test_counter_watch_warns_while_a_fault_counter_grows():
    from go2_common.diagnostics import OK, WARN, CounterWatch

    late = CounterWatch(("late_mpc",), "ticks", share=0.01)
    assert late.check({"ticks": 500, "late_mpc": 20}) == (WARN, "late_mpc +20 in 500 ticks")
    assert late.check({"ticks": 1000, "late_mpc": 25}) == (OK, "ok")  # 5 of 500: 1 %, not above
    assert late.check({"ticks": 1500, "late_mpc": 31})[0] == WARN  # 6 of 500
    assert late.check({"ticks": 2000, "late_mpc": 31}) == (OK, "ok")  # the past does not count
    faults = CounterWatch(("fallbacks", "rejected"))
    assert faults.check({"fallbacks": 0, "rejected": 0}) == (OK, "ok")
    assert faults.check({"fallbacks": 2, "rejected": 1}) == (WARN, "fallbacks +2; rejected +1")
