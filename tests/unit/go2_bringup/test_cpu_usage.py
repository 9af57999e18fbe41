"""CpuUsage: cores and CPU per tick from samples, against hand-computed values."""

import pytest

from go2_bringup.cpu_usage import CpuUsage


def test_cores_and_ms_per_tick_from_windows():
    usage = CpuUsage()
    # 3 windows of 0.5 s wall; the ccmpc uses 0.25, 0.25, 0.40 s of CPU in them; the
    # simulation advances 0.5, 0.5, 0.25 s (250, 250, 125 ticks of 2 ms).
    usage.add(10.0, 1.0, {"ccmpc": 5.0, "bridge": 2.0})
    usage.add(10.5, 1.5, {"ccmpc": 5.25, "bridge": 2.1})
    usage.add(11.0, 2.0, {"ccmpc": 5.5, "bridge": 2.2})
    usage.add(11.5, 2.25, {"ccmpc": 5.9, "bridge": 2.3})
    report = usage.report()
    # mean: 0.9 s CPU over 1.5 s wall = 0.6 cores; bridge 0.3 s / 1.5 s = 0.2
    assert report["node_cpu_cores"] == {"ccmpc": pytest.approx(0.6), "bridge": pytest.approx(0.2)}
    d = report["node_cpu_detail"]["ccmpc"]
    assert d["cores_p50"] == pytest.approx(0.5)  # windows 0.5, 0.5, 0.8
    # per tick: 250/250 ms over 250 ticks = 1.0 ms, 400 ms / 125 ticks = 3.2 ms; mean 900/625
    assert d["ms_per_tick_p50"] == pytest.approx(1.0)
    assert d["ms_per_tick_mean"] == pytest.approx(900 / 625, abs=1e-4)
    assert 3.0 < d["ms_per_tick_p99"] <= 3.2


def test_stalled_windows_count_for_cores_only_and_few_samples_give_nothing():
    usage = CpuUsage()
    assert usage.report() == {"node_cpu_cores": {}, "node_cpu_detail": {}}
    usage.add(0.0, 0.0, {"policy": 1.0})
    usage.add(0.0, 0.0, {"policy": 9.0})  # no wall time passed: ignored
    usage.add(1.0, 0.0, {"policy": 1.5})  # stuck at tick 0
    report = usage.report()
    assert report["node_cpu_cores"] == {"policy": 0.5}
    assert "ms_per_tick_mean" not in report["node_cpu_detail"]["policy"]


def test_a_node_missing_from_the_first_sample_is_left_out():
    usage = CpuUsage()
    usage.add(0.0, 0.0, {"bridge": 0.0})
    usage.add(1.0, 1.0, {"bridge": 0.5, "recorder": 0.3})
    assert set(usage.report()["node_cpu_cores"]) == {"bridge"}
