"""The diagnostic_aggregator stand-in as a process: a node that stops reporting turns
STALE on /diagnostics_agg, while one that goes on stays as it reports itself."""

import time

import pytest

rclpy = pytest.importorskip("rclpy")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402

from go2_common.diagnostics import WARN, diagnostic_array  # noqa: E402
from harness import NodeProcess  # noqa: E402

pytestmark = pytest.mark.dds


def test_a_node_that_stops_reporting_turns_stale(tmp_path):
    rclpy.init()
    node = rclpy.create_node("diagnostics_source")
    agg = NodeProcess("go2_tools", "diagnostic_aggregator", {"stale_after_s": 1.0, "publish_period_s": 0.2},
                      tmp_path / "aggregator.log")
    reports: list[DiagnosticArray] = []
    try:
        pub = node.create_publisher(DiagnosticArray, "/diagnostics", 10)
        node.create_subscription(DiagnosticArray, "/diagnostics_agg", reports.append, 10)
        deadline = time.monotonic() + 60.0
        started = None

        def levels() -> dict:
            return {s.name: s.level[0] for s in reports[-1].status} if reports else {}

        while time.monotonic() < deadline:
            # "ccmpc" reports for the first 2 s only; "llc" (WARN) all along.
            now = time.monotonic()
            if started is None and reports:
                started = now
            if started is not None and now - started < 2.0:
                pub.publish(diagnostic_array("ccmpc", "ok", {"solved": 1}))
            pub.publish(diagnostic_array("llc", "late inputs", {"ticks": 1}, WARN))
            rclpy.spin_once(node, timeout_sec=0.1)
            if started is not None and now - started > 2.0 and levels().get("/go2/ccmpc") == 3:
                break
        seen = levels()
    finally:
        agg.stop()
        node.destroy_node()
        rclpy.shutdown()
    assert seen.get("/go2/ccmpc") == 3, (seen, agg.log_path.read_text()[-2000:])  # STALE
    assert seen.get("/go2/llc") == WARN[0]  # as it reports itself
    assert seen.get("/go2") == 3  # the worst
    stale = next(s for s in reports[-1].status if s.name == "/go2/ccmpc")
    assert stale.message.startswith("no update for") and {kv.key for kv in stale.values} == {"solved"}
