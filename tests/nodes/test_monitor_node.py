"""bringup's monitor over real DDS: it records every controller transition, also those
that arrive while it is busy (a reader of depth 1 would keep only the newest)."""

from __future__ import annotations

import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from go2_bringup.monitor import RunMonitor  # noqa: E402
from go2_bringup.summary import safety_stop  # noqa: E402
from go2_common.ros_support import LATCHED_QOS  # noqa: E402
from go2_common.scenario import parse_scenario  # noqa: E402

from harness import spin_until  # noqa: E402


def test_transitions_published_while_the_monitor_does_not_spin_are_all_recorded():
    rclpy.init()
    try:
        monitor = RunMonitor((0.5, 0.0, 0.0), parse_scenario("flat"))
        executor = SingleThreadedExecutor()
        executor.add_node(monitor)
        estimator = Node("fake_state_estimator")  # publishes /controller/status as the estimator does
        status = estimator.create_publisher(String, "/controller/status", LATCHED_QOS)
        status.publish(String(data="PASSIVE: node started (t=0.000 s)"))
        assert spin_until(monitor, lambda: len(monitor.record.controller_states) == 1, 10.0, executor)
        # Three transitions in quick succession while the monitor is busy elsewhere.
        for text in ("STAND_UP: auto stand-up (t=0.200 s)",
                     "LOCOMOTION: auto locomotion: inputs fresh (t=2.544 s)",
                     "DAMPING: policy action stale: age 26 ticks > 25 (t=2.892 s)"):
            status.publish(String(data=text))
            time.sleep(0.01)
        time.sleep(0.3)
        assert spin_until(monitor, lambda: len(monitor.record.controller_states) == 4, 10.0, executor), \
            monitor.record.controller_states
        assert [s for _, s, _ in monitor.record.controller_states] == ["PASSIVE", "STAND_UP", "LOCOMOTION", "DAMPING"]
        # Each reason without the time stamp, which is the first element already.
        assert monitor.record.controller_states[2] == (2.544, "LOCOMOTION", "auto locomotion: inputs fresh")
        assert monitor.record.locomotion_start_s == 2.544
        assert safety_stop(monitor.record.controller_states, 2.544) == {
            "t_s": 2.892, "reason": "policy action stale: age 26 ticks > 25"}
        estimator.destroy_node()
        monitor.destroy_node()
    finally:
        rclpy.shutdown()
