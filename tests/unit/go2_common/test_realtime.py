"""SCHED_FIFO scheduling from GO2_RT_PRIORITY (go2_common.realtime)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest

from go2_common import realtime


def test_priority_parsing():
    assert realtime.parse_priority(None) is None
    assert realtime.parse_priority("  ") is None
    assert realtime.parse_priority("70") == 70
    for bad in ("0", "100", "-5", "high", "7.5"):
        with pytest.raises(realtime.RealtimeError):
            realtime.parse_priority(bad)


def test_a_bad_value_is_a_warning_not_a_crash():
    warnings, infos = [], []
    assert realtime.apply_from_env(infos.append, warnings.append, {realtime.RT_PRIORITY_ENV: "120"}) is None
    assert len(warnings) == 1 and "1..99" in warnings[0] and not infos
    assert realtime.apply_from_env(infos.append, warnings.append, {}) is None
    assert len(warnings) == 1 and not infos  # unset: nothing to do, nothing said


@pytest.mark.skipif(not hasattr(os, "sched_setscheduler"), reason="Linux only")
def test_every_thread_of_the_process_goes_to_fifo():
    # In a child process (this one must stay a normal process): start a thread first,
    # as rclpy's DDS threads are there before the node applies its priority.
    child = textwrap.dedent("""
        import os, threading, time
        from go2_common import realtime
        stop = threading.Event()
        worker = threading.Thread(target=stop.wait); worker.start()
        out = []
        applied = realtime.apply_from_env(out.append, out.append, {"GO2_RT_PRIORITY": "7"})
        policies = {int(t): os.sched_getscheduler(int(t)) for t in os.listdir("/proc/self/task")}
        prios = {t: os.sched_getparam(t).sched_priority for t in policies}
        stop.set(); worker.join()
        print(applied, len(policies), sorted(set(policies.values())), sorted(set(prios.values())), out)
    """)
    result = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True,
                            env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)), timeout=60)
    assert result.returncode == 0, result.stderr
    if "needs root" in result.stdout:
        pytest.skip("no privilege for SCHED_FIFO here: " + result.stdout)
    applied, threads, policies, prios = result.stdout.split(" ", 4)[:4]
    assert applied == "7" and int(threads) == 2
    assert policies == f"[{os.SCHED_FIFO}]" and prios == "[7]", result.stdout


def test_cpu_list_parsing():
    assert realtime.parse_cpus(None) is None and realtime.parse_cpus(" ") is None
    assert realtime.parse_cpus("1") == {1}
    assert realtime.parse_cpus("0,2") == {0, 2}
    assert realtime.parse_cpus("0-3, 6") == {0, 1, 2, 3, 6}
    for bad in ("a", "-1", "3-1", "1,,2", "1.5"):
        with pytest.raises(realtime.RealtimeError):
            realtime.parse_cpus(bad)


def test_a_bad_or_unavailable_cpu_is_a_warning_not_a_crash():
    warnings, infos = [], []
    env = realtime.CPU_AFFINITY_ENV
    assert realtime.apply_affinity_from_env(infos.append, warnings.append, {env: "x"}) is None
    assert len(warnings) == 1 and "CPU list" in warnings[0]
    if hasattr(os, "sched_getaffinity"):
        missing = max(os.sched_getaffinity(0)) + 1
        assert realtime.apply_affinity_from_env(infos.append, warnings.append, {env: str(missing)}) is None
        assert len(warnings) == 2 and f"[{missing}] not available" in warnings[1]
    assert realtime.apply_affinity_from_env(infos.append, warnings.append, {}) is None
    assert len(warnings) in (1, 2) and not infos


@pytest.mark.skipif(not hasattr(os, "sched_setaffinity"), reason="Linux only")
def test_every_thread_of_the_process_is_pinned():
    # In a child process, with a thread started before the pinning (as rclpy's DDS
    # threads are) and one after (which inherits it).
    cpu = min(os.sched_getaffinity(0))
    child = textwrap.dedent(f"""
        import os, threading
        from go2_common import realtime
        stop = threading.Event()
        before = threading.Thread(target=stop.wait); before.start()
        out = []
        applied = realtime.apply_affinity_from_env(out.append, out.append, {{"GO2_CPU_AFFINITY": "{cpu}"}})
        after = threading.Thread(target=stop.wait); after.start()
        cpus = {{int(t): sorted(os.sched_getaffinity(int(t))) for t in os.listdir("/proc/self/task")}}
        stop.set(); before.join(); after.join()
        print(sorted(applied), len(cpus), sorted(set(map(tuple, cpus.values()))), out)
    """)
    result = subprocess.run([sys.executable, "-c", child], capture_output=True, text=True,
                            env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)), timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith(f"[{cpu}] 3 [({cpu},)] ['pinned to CPU(s) [{cpu}] (2 threads)']"), result.stdout


def test_freezing_the_collector_collects_the_garbage_and_keeps_the_live_objects_out_of_it():
    import gc
    import weakref

    from go2_common.realtime import freeze_garbage_collector

    class Node:
        pass

    garbage = Node()
    garbage.self = garbage  # a reference cycle: only the collector frees it
    dead = weakref.ref(garbage)
    del garbage
    live = [Node() for _ in range(1000)]
    try:
        frozen, elapsed_ms = freeze_garbage_collector()
        assert dead() is None  # collected before the freeze
        assert frozen >= len(live) and elapsed_ms >= 0.0
        assert gc.get_freeze_count() == frozen
    finally:
        gc.unfreeze()
