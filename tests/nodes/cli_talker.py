"""Publisher process for the ros2 CLI tests (tests/nodes/test_ros2_cli.py).

Node ``cli_talker`` publishes, until killed:

* ``/cli/lowstate`` go2_msgs/LowState at 200 Hz: ``tick`` counts up from 0,
  ``motor_state[i].q = 0.1 * i``, ``foot_force = [10, 20, 30, 40]``, frame_id ``base``;
* ``/cli/chatter`` std_msgs/String at 20 Hz: ``"hello <n>"``;
* ``/cli/counted`` std_msgs/String at 2 Hz, which it also subscribes to itself, so that
  ``topic info`` has one publisher and one subscription to count (no other test process
  uses this topic).
Prints ``ready`` once its endpoints exist.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String

from go2_msgs.msg import LowState

LOWSTATE_RATE_HZ = 200.0
CHATTER_RATE_HZ = 20.0


def main() -> None:
    rclpy.init()
    node = Node("cli_talker")
    lowstate_pub = node.create_publisher(LowState, "/cli/lowstate", 10)
    chatter_pub = node.create_publisher(String, "/cli/chatter", 10)
    counted_pub = node.create_publisher(String, "/cli/counted", 10)
    node.create_subscription(String, "/cli/counted", lambda _msg: None, 10)
    state = {"tick": 0, "chatter": 0}
    template = LowState()
    template.header.frame_id = "base"
    for i, motor in enumerate(template.motor_state):
        motor.q = 0.1 * i
        motor.mode = 1
    template.foot_force = [10.0, 20.0, 30.0, 40.0]

    def publish_lowstate() -> None:
        template.tick = state["tick"]
        template.header.stamp = node.get_clock().now().to_msg()
        lowstate_pub.publish(template)
        state["tick"] += 1

    def publish_chatter() -> None:
        chatter_pub.publish(String(data=f"hello {state['chatter']}"))
        state["chatter"] += 1

    node.create_timer(1.0 / LOWSTATE_RATE_HZ, publish_lowstate)
    node.create_timer(1.0 / CHATTER_RATE_HZ, publish_chatter)
    node.create_timer(0.5, lambda: counted_pub.publish(String(data="counted")))
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


if __name__ == "__main__":
    main()
