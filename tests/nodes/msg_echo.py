"""Echo process for the message round-trip test.

Subscribes ``/roundtrip/<Type>`` for every go2_msgs message and republishes each
message unchanged on ``/roundtrip_echo/<Type>``.  Runs until killed.
"""

from __future__ import annotations

import sys

import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy

import go2_msgs.msg

QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)


def main() -> None:
    names = sys.argv[1].split(",")
    rclpy.init()
    node = Node("roundtrip_echo")
    keep = []
    for name in names:
        msg_type = getattr(go2_msgs.msg, name)
        pub = node.create_publisher(msg_type, f"/roundtrip_echo/{name}", QOS)
        keep.append(node.create_subscription(msg_type, f"/roundtrip/{name}", pub.publish, QOS))
        keep.append(pub)
    print("ready", flush=True)
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass


if __name__ == "__main__":
    main()
