"""The ROS 2 node of ``go2_tools.foxglove_bridge`` (see there)."""

from __future__ import annotations

import foxglove
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy

from go2_common.ros_support import run_spinning_node
from go2_tools.foxglove_bridge import DEFAULT_PORT, DEFAULT_TOPICS, ros2msg_schema
from go2_tools.interfaces import message_class
from go2_tools.qos import adapted_qos


class _Replay(foxglove.ServerListener):
    """Send a latched topic's last message to a client when it subscribes."""

    def __init__(self, latched: dict) -> None:
        self.latched = latched

    def on_subscribe(self, client, channel) -> None:
        entry = self.latched.get(channel.topic)
        if entry is not None and entry[1] is not None:
            entry[0].log(entry[1])


class FoxgloveBridge(Node):
    """Forward the raw CDR of the ``topics`` parameter's topics to a Foxglove WebSocket server
    on ``host``:``port`` (parameters; port 0 picks a free one, see ``self.server.port``)."""

    def __init__(self, **kwargs) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        port = int(self.declare_parameter("port", DEFAULT_PORT).value)
        host = str(self.declare_parameter("host", "0.0.0.0").value)
        # Resolved (namespace, remaps) as the graph names them.
        self.topics = tuple(self.resolve_topic_name(t)
                            for t in self.declare_parameter("topics", list(DEFAULT_TOPICS)).value)
        #: topic -> [channel, last message] of the latched (transient-local) topics.
        self.latched: dict[str, list] = {}
        self.server = foxglove.start_server(name="go2_stack", host=host, port=port,
                                            server_listener=_Replay(self.latched))
        self.channels: dict[str, foxglove.Channel | None] = {}
        self._forwarders = {}
        self.forwarded = 0
        self.create_timer(0.5, self.discover)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.server.port}, "
                               f"topics {', '.join(self.topics)}")

    def discover(self) -> None:
        """Open a channel and a raw subscription for each wanted topic once it has a publisher."""
        for topic, types in self.get_topic_names_and_types():
            if topic not in self.topics or topic in self.channels:
                continue
            publishers = self.get_publishers_info_by_topic(topic)
            if not publishers:
                continue
            type_name = types[0]
            try:
                cls = message_class(type_name)
                schema_name, schema_data = ros2msg_schema(type_name)
            except Exception as exc:  # noqa: BLE001 - one unknown type must not stop the view
                self.get_logger().warn(f"not forwarding {topic} ({type_name}): {exc}")
                self.channels[topic] = None
                continue
            channel = foxglove.Channel(topic, message_encoding="cdr",
                                       schema=foxglove.Schema(name=schema_name, encoding="ros2msg",
                                                              data=schema_data))
            self.channels[topic] = channel
            latched = any(p.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in publishers)
            entry = self.latched.setdefault(topic, [channel, None]) if latched else None

            def forward(data: bytes, _channel=channel, _entry=entry) -> None:
                if _entry is not None:
                    _entry[1] = data
                _channel.log(data)
                self.forwarded += 1

            self._forwarders[topic] = self.create_subscription(
                cls, topic, forward, adapted_qos(publishers, depth=10), raw=True)

    def close(self) -> None:
        self.server.stop()


def main(args=None) -> None:
    run_spinning_node(FoxgloveBridge, args)
