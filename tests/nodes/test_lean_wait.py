"""go2_tools.lean_wait over real DDS: a burst from another process is taken in one wait.

A publisher process sends 40 std_msgs/String ("m0" .. "m39") back-to-back once it sees
the test's subscription, then stays up (reliable delivery).  The test waits until the
burst is queued and calls ``wait_and_take`` once: all 40 come out of that one call, in
order, with rmw message info -- what lets ``ros2 topic hz`` and ``ros2 bag record`` keep
up with 500 Hz topics (rclpy's executor hands over one message per ``spin_once``).
Then a wait with nothing queued returns 0 after its timeout.
"""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from go2_tools import lean_wait  # noqa: E402
from harness import end_helper  # noqa: E402

pytestmark = [pytest.mark.dds,
              pytest.mark.skipif(not lean_wait.AVAILABLE, reason="rclpy has no wait-set binding")]

TOPIC = "/lean_wait_test/burst"
BURST = 40
QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

PUBLISHER = f"""
import sys, time, rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("lean_wait_burst")
pub = node.create_publisher(String, "{TOPIC}", QoSProfile(depth=100,
    reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST))
deadline = time.monotonic() + 30
while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
    time.sleep(0.05)
time.sleep(0.3)  # the subscription's end of the match settles
for i in range({BURST}):
    pub.publish(String(data=f"m{{i}}"))
print("sent", flush=True)
sys.stdin.read()  # until the test closes stdin
"""


@pytest.fixture()
def node():
    rclpy.init()
    created = rclpy.create_node("lean_wait_test")
    try:
        yield created
    finally:
        created.destroy_node()
        rclpy.try_shutdown()


@pytest.mark.parametrize("raw", [False, True])
def test_burst_is_taken_in_one_wait(node, raw):
    sub = node.create_subscription(String, TOPIC, lambda _msg: None, QOS, raw=raw)
    waiter = lean_wait.LeanWaiter(node.context)
    publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER], stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE, text=True)
    try:
        assert publisher.stdout.readline().strip() == "sent"
        time.sleep(0.5)  # delivery of the burst into the subscription's queue
        taken = []
        count = waiter.wait_and_take([sub], 5.0, lambda s, msg, info: taken.append((s, msg, info)), raw)
        assert count == BURST == len(taken)
        texts = [deserialize_message(msg, String).data if raw else msg.data for _s, msg, _i in taken]
        assert texts == [f"m{i}" for i in range(BURST)]
        assert all(s is sub for s, _m, _i in taken)
        info = taken[-1][2]
        assert info["received_timestamp"] >= info["source_timestamp"] > 0
        start = time.monotonic()
        assert waiter.wait_and_take([sub], 0.2, lambda *_a: None, raw) == 0
        assert 0.15 <= time.monotonic() - start < 2.0
    finally:
        publisher.stdin.close()
        end_helper(publisher, sig=None)


def test_no_subscriptions_take_nothing(node):
    assert lean_wait.LeanWaiter(node.context).wait_and_take([], 0.0, lambda *_a: None) == 0
