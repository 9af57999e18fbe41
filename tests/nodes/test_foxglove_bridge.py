"""The Foxglove bridge (go2_tools.foxglove_bridge) as its own process over real DDS: a
WebSocket client speaking the Foxglove protocol sees the channels advertised with their
ros2msg schemas, subscribes, and decodes the CDR it receives into what was published."""

from __future__ import annotations

import subprocess
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")
pytest.importorskip("websockets.sync.client")

from geometry_msgs.msg import TransformStamped  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from tf2_msgs.msg import TFMessage  # noqa: E402

from go2_bringup.launcher import find_executable  # noqa: E402
from harness import FoxgloveListener, end_helper, free_port  # noqa: E402

pytestmark = pytest.mark.dds

JOINTS = [f"{leg}_{j}_joint" for leg in ("FR", "FL", "RR", "RL") for j in ("hip", "thigh", "calf")]


def test_a_foxglove_client_receives_tf_and_joint_states():
    port = free_port()
    proc = subprocess.Popen([str(find_executable("go2_tools", "foxglove_bridge")), "--ros-args",
                             "-p", f"port:={port}", "-p", "host:=127.0.0.1"],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rclpy.init()
    node = rclpy.create_node("foxglove_test_publisher")
    js = JointState(name=JOINTS, position=[0.1 * i for i in range(12)])
    tf = TFMessage(transforms=[TransformStamped()])
    tf.transforms[0].header.frame_id, tf.transforms[0].child_frame_id = "odom", "base_link"
    tf.transforms[0].transform.translation.z = 0.3
    listener = FoxgloveListener(port, ("/tf", "/joint_states"), timeout=60.0).start()
    try:
        pub_tf = node.create_publisher(TFMessage, "/tf", 10)
        pub_js = node.create_publisher(JointState, "/joint_states", 10)
        deadline = time.monotonic() + 60.0
        while not listener.done and listener.error is None and time.monotonic() < deadline:
            pub_tf.publish(tf)
            pub_js.publish(js)
            time.sleep(0.05)
        listener.join(5.0)
    finally:
        node.destroy_node()
        rclpy.shutdown()
        end_helper(proc)
    output = proc.stdout.read()
    assert listener.error is None, f"{listener.error!r}; bridge output:\n{output}"
    assert set(listener.received) == {"/tf", "/joint_states"}, (
        f"advertised {sorted(listener.channels)}; bridge output:\n{output}")
    for topic, type_name in (("/tf", "tf2_msgs/msg/TFMessage"), ("/joint_states", "sensor_msgs/msg/JointState")):
        ch = listener.channels[topic]
        assert ch["encoding"] == "cdr" and ch["schemaEncoding"] == "ros2msg" and ch["schemaName"] == type_name
    assert "MSG: geometry_msgs/TransformStamped" in listener.channels["/tf"]["schema"]  # complete definition
    got_js = deserialize_message(listener.received["/joint_states"], JointState)
    assert list(got_js.name) == JOINTS and list(got_js.position) == pytest.approx(js.position)
    got_tf = deserialize_message(listener.received["/tf"], TFMessage)
    assert got_tf.transforms[0].child_frame_id == "base_link"
    assert got_tf.transforms[0].transform.translation.z == pytest.approx(0.3)
