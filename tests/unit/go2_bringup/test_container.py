"""``--compose``: its groups, the processes they give, the container's specification, and
the CPU accounting of a composed process's threads (go2_bringup.cli / container / launcher)."""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="the cli module imports rclpy (run via scripts/test.py)")

from go2_bringup.cli import compose_groups, launch_units  # noqa: E402
from go2_bringup.container import ContainerError, parse_spec  # noqa: E402
from go2_bringup.launcher import NodeSpec, ProcessGroup  # noqa: E402


def test_groups_are_parsed_and_none_is_none():
    assert compose_groups("none") == () and compose_groups("") == ()
    assert compose_groups("bridge+estimator") == (("bridge", "estimator"),)
    assert compose_groups("bridge+estimator, ccmpc+policy") == (("bridge", "estimator"), ("ccmpc", "policy"))


@pytest.mark.parametrize("text, says", [
    ("bridge+recorder", "cannot compose recorder"),
    ("bridge", "two nodes or more"),
    ("bridge+estimator,estimator+ccmpc", "estimator in more than one group"),
    ("bridge+bridge", "bridge in more than one group"),
])
def test_bad_groups_are_refused_with_the_reason(text, says):
    with pytest.raises(argparse.ArgumentTypeError, match=says):
        compose_groups(text)


def _specs(*names):
    return [NodeSpec(n, f"{n}_pkg", n) for n in names]


def test_a_group_takes_the_place_of_its_first_node_in_its_own_order_and_the_rest_stay_alone():
    units = launch_units(_specs("estimator", "ccmpc", "policy", "robot_state", "bridge"),
                         (("bridge", "estimator"),))
    assert [[s.name for s in u] for u in units] == [["bridge", "estimator"], ["ccmpc"], ["policy"], ["robot_state"]]


def test_a_group_node_the_run_does_not_have_is_left_out():
    units = launch_units(_specs("estimator", "ccmpc", "bridge"), (("ccmpc", "policy"),))  # mpc_pd: no policy
    assert [[s.name for s in u] for u in units] == [["estimator"], ["ccmpc"], ["bridge"]]


def _entry(name="bridge", package="sim_bridge_node"):
    return {"name": name, "package": package, "ros_args": ["--ros-args"], "rt_priority": None, "cpus": None}


def test_the_container_specification_is_checked():
    assert parse_spec(json.dumps([_entry()]))[0]["name"] == "bridge"
    for text, says in [("[", "not JSON"), ("[]", "non-empty list"), (json.dumps([{"name": "x"}]), "needs name"),
                       (json.dumps([_entry(package="go2_tools")]), "cannot be composed"),
                       (json.dumps([_entry(), _entry()]), "listed twice"),
                       (json.dumps([_entry(name="a_very_long_node_name")]), "too long")]:
        with pytest.raises(ContainerError, match=says):
            parse_spec(text)


BURNER = textwrap.dedent("""
    import ctypes, threading, time
    def burn(name, seconds):
        ctypes.CDLL(None).prctl(15, ctypes.c_char_p(name.encode()), 0, 0, 0)
        end = time.thread_time() + seconds
        while time.thread_time() < end:
            pass
    threads = [threading.Thread(target=burn, args=("go2:bridge", 0.6)),
               threading.Thread(target=burn, args=("go2:estimator", 0.2))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    burn("main", 0.3)  # the process's own thread: neither node's
    print("done", flush=True)
    time.sleep(30)
""")


def test_a_composed_process_splits_its_cpu_by_node_thread(tmp_path):
    group = ProcessGroup(out=open(tmp_path / "log.txt", "w"))
    group.start_command("bridge+estimator", [sys.executable, "-c", BURNER])
    proc = group.procs.pop("bridge+estimator")
    group.procs.update(bridge=proc, estimator=proc)
    group.composed["bridge+estimator"] = ("bridge", "estimator")
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and "done" not in (tmp_path / "log.txt").read_text():
            group.cpu_seconds()  # sampled while the node threads run, as bringup does
            time.sleep(0.05)
        time.sleep(0.2)
        usage = group.cpu_seconds()  # the node threads have ended: their last values hold
        assert group.crashed() == []
    finally:
        group.stop_all(grace_s=1.0)
    # Burned thread CPU (time.thread_time), with /proc's 10 ms resolution and the
    # interpreter's start-up (~0.05-0.2 s in the main thread) as the tolerance.
    assert usage["bridge"] == pytest.approx(0.6, abs=0.05)
    assert usage["estimator"] == pytest.approx(0.2, abs=0.05)
    assert 0.3 <= usage["bridge+estimator"] <= 0.8


def test_a_node_composed_with_the_bridge_ends_with_it_without_counting_as_a_crash(tmp_path):
    group = ProcessGroup(out=open(tmp_path / "log.txt", "w"))
    group.start_command("bridge+estimator", [sys.executable, "-c", "pass"])
    proc = group.procs.pop("bridge+estimator")
    group.procs.update(bridge=proc, estimator=proc)
    group.expected_exit.add("bridge")
    proc.wait(timeout=30)
    assert group.crashed() == []
    failing = subprocess.Popen([sys.executable, "-c", "raise SystemExit(3)"])
    failing.wait(timeout=30)
    group.procs.update(bridge=failing, estimator=failing)
    assert group.crashed() == [("estimator", 3)]


def test_the_container_refuses_a_bad_specification_with_exit_2():
    run = subprocess.run([sys.executable, "-m", "go2_bringup.container", "[]"], capture_output=True,
                         text=True, timeout=60, cwd=Path(__file__).parent)
    assert run.returncode == 2 and "non-empty list" in run.stderr
