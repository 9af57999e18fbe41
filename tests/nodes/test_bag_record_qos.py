"""The recorder keeps recording a topic when a publisher with other QoS joins it.

Real DDS, two publisher processes on one std_msgs/String topic:

1. a latched publisher (reliable, transient-local: like bringup's /cmd_vel) sends
   "latched" once; the recorder (``go2_tools.bag_recorder``, lean mode, in this
   process) subscribes transient-local, as rosbag2 does when every publisher is;
2. then a volatile publisher (like ``ros2 topic pub``) joins and, once it has a
   matching reader, sends "volatile 0" .. "volatile 4".

A transient-local reader does not match a volatile writer: before the recorder
re-subscribed, the second publisher never saw a reader and none of its messages
reached the bag.  Checked: the bag holds all six messages.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.serialization import deserialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from go2_tools.bag_reader import BagReader  # noqa: E402
from go2_tools.bag_recorder import BagRecorder  # noqa: E402
from harness import end_helper  # noqa: E402

pytestmark = pytest.mark.dds

TOPIC = "/bag_qos_test/command"

PUBLISHER = """
import sys, time, rclpy
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
durability, count = sys.argv[1], int(sys.argv[2])
rclpy.init()
node = rclpy.create_node("bag_qos_" + durability)
qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy[durability.upper()])
pub = node.create_publisher(String, "%s", qos)
if durability == "transient_local":
    pub.publish(String(data="latched"))
else:
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    for i in range(count):
        pub.publish(String(data=f"volatile {i}"))
        time.sleep(0.1)
print("sent", pub.get_subscription_count(), flush=True)
sys.stdin.read()  # until the test closes stdin
""" % TOPIC


def _publisher(durability: str, count: int = 0) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", PUBLISHER, durability, str(count)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)


def _spin(recorder: BagRecorder, seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        recorder.spin_once(0.05)


def test_a_volatile_publisher_joining_a_latched_topic_is_recorded(tmp_path):
    rclpy.init()
    node = rclpy.create_node("bag_qos_recorder")
    latched = _publisher("transient_local")
    volatile = None
    try:
        assert latched.stdout.readline().startswith("sent")
        recorder = BagRecorder(node, tmp_path / "bag", topics=[TOPIC], log=lambda _text: None)
        recorder.start(lean=True)
        deadline = time.monotonic() + 15
        while recorder.stats.message_count < 1 and time.monotonic() < deadline:
            recorder.spin_once(0.05)
        # The latched message, published before the recorder started: it subscribed
        # transient-local.
        assert recorder.stats.message_count == 1

        volatile = _publisher("volatile", 5)
        done = []

        def wait_for_volatile() -> None:
            done.append(volatile.stdout.readline())

        reader = threading.Thread(target=wait_for_volatile, daemon=True)
        reader.start()
        deadline = time.monotonic() + 30
        while not done and time.monotonic() < deadline:
            recorder.spin_once(0.05)
        _spin(recorder, 0.5)
        recorder.stop()
        assert done and done[0].split() == ["sent", "1"], done
    finally:
        for proc in (latched, volatile):
            if proc is not None:
                proc.stdin.close()
                end_helper(proc, sig=None)
        node.destroy_node()
        rclpy.try_shutdown()

    with BagReader(tmp_path / "bag") as bag:
        texts = [deserialize_message(m.raw, String).data for m in bag.messages([TOPIC])]
    assert texts == ["latched"] + [f"volatile {i}" for i in range(5)]
