"""The ROS side of ``go2_tools.diagnostic_aggregator``: /diagnostics in, /diagnostics_agg out."""

from __future__ import annotations

import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from go2_common.names import DIAGNOSTICS, DIAGNOSTICS_AGG
from go2_common.ros_support import declare_config, run_spinning_node
from go2_tools.diagnostic_aggregator import Aggregator, AggregatorConfig


class DiagnosticAggregator(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("diagnostic_aggregator", **kwargs)
        self.aggregator = Aggregator(declare_config(self, AggregatorConfig()))
        self._pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_AGG, 10)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, 50)
        self.create_timer(self.aggregator.config.publish_period_s, self.publish)

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        now = time.monotonic()
        for status in msg.status:
            level = status.level[0] if isinstance(status.level, bytes) else int(status.level)
            self.aggregator.update(status.name, level, status.message,
                                   [(kv.key, kv.value) for kv in status.values], now, status.hardware_id)

    def publish(self) -> None:
        msg = DiagnosticArray()
        msg.header.stamp = self.get_clock().now().to_msg()
        for item in self.aggregator.report(time.monotonic()):
            msg.status.append(DiagnosticStatus(level=bytes([item.level]), name=item.name, message=item.message,
                                               hardware_id=item.hardware_id,
                                               values=[KeyValue(key=k, value=v) for k, v in item.values]))
        self._pub.publish(msg)


def main(args=None) -> None:
    run_spinning_node(DiagnosticAggregator, args, setup_errors=(ValueError,))
