"""Every go2_msgs message crosses between two processes through rclpy and arrives equal.

The test fills each message with random values of the right type (via the
message's own field introspection), publishes it to a separate echo process
(tests/nodes/msg_echo.py) over real DDS and compares what comes back.
"""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")
go2_msgs_msg = pytest.importorskip("go2_msgs.msg")

from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from harness import end_helper  # noqa: E402

pytestmark = pytest.mark.dds

MESSAGE_NAMES = ["MotorCmd", "LowCmd", "MotorState", "IMUState", "LowState",
                 "MpcOutput", "PolicyAction", "EstimatedState"]
QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)

_INT_RANGES = {"uint8": (0, 255), "uint16": (0, 65535), "uint32": (0, 2**32 - 1),
               "uint64": (0, 2**63), "int8": (-128, 127), "int32": (-2**31, 2**31 - 1),
               "int64": (-2**62, 2**62), "octet": (0, 255)}


def _random_scalar(type_name: str, rng: np.random.Generator):
    # rosidl names IDL types: float = float32, double = float64, boolean = bool.
    type_name = {"float": "float32", "double": "float64", "boolean": "bool"}.get(type_name, type_name)
    if type_name == "float32":
        return float(np.float32(rng.normal(0, 100)))
    if type_name == "float64":
        return float(rng.normal(0, 100))
    if type_name == "bool":
        return bool(rng.integers(0, 2))
    if type_name == "string":
        return "frame_" + str(rng.integers(0, 1000))
    if type_name in _INT_RANGES:
        lo, hi = _INT_RANGES[type_name]
        return int(rng.integers(lo, hi, dtype=np.uint64 if lo >= 0 else np.int64))
    raise AssertionError(f"no generator for {type_name}")


def _message_class(type_name: str):
    package, name = type_name.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), name)


def fill_random(msg, rng: np.random.Generator):
    """Set every field of ``msg`` (recursively) to a random value of its type."""
    for field, type_name in msg.get_fields_and_field_types().items():
        match = re.fullmatch(r"(.+?)\[(\d+)\]", type_name)
        base, count = (match.group(1), int(match.group(2))) if match else (type_name, None)
        if "/" in base:
            make = lambda: fill_random(_message_class(base)(), rng)  # noqa: E731
        else:
            make = lambda: _random_scalar(base, rng)  # noqa: E731
        if base == "builtin_interfaces/Time":
            value = _message_class(base)(sec=int(rng.integers(0, 2**31 - 1)),
                                         nanosec=int(rng.integers(0, 999_999_999)))
            setattr(msg, field, value)
            continue
        if count is None:
            setattr(msg, field, make())
        else:
            values = [make() for _ in range(count)]
            current = getattr(msg, field)
            if isinstance(current, np.ndarray):
                values = np.array(values, dtype=current.dtype)
            setattr(msg, field, values)
    return msg


def _messages_equal(a, b) -> bool:
    return a == b


@pytest.fixture(scope="module")
def echo_process():
    script = Path(__file__).with_name("msg_echo.py")
    proc = subprocess.Popen([sys.executable, str(script), ",".join(MESSAGE_NAMES)],
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "ready"
        yield proc
    finally:
        end_helper(proc)


@pytest.fixture(scope="module")
def node():
    rclpy.init()
    node = rclpy.create_node("roundtrip_test")
    yield node
    node.destroy_node()
    rclpy.shutdown()


@pytest.mark.parametrize("name", MESSAGE_NAMES)
def test_message_roundtrip(name, node, echo_process):
    msg_type = getattr(go2_msgs_msg, name)
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    sent = [fill_random(msg_type(), rng) for _ in range(3)]
    received = []
    sub = node.create_subscription(msg_type, f"/roundtrip_echo/{name}", received.append, QOS)
    pub = node.create_publisher(msg_type, f"/roundtrip/{name}", QOS)
    try:
        deadline = time.monotonic() + 20.0
        # Wait for discovery in both directions before sending.
        while (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0) \
                and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
        assert pub.get_subscription_count() > 0, "echo process never subscribed"
        for msg in sent:
            pub.publish(msg)
        while len(received) < len(sent) and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.05)
    finally:
        node.destroy_subscription(sub)
        node.destroy_publisher(pub)
    assert len(received) == len(sent), f"received {len(received)} of {len(sent)} {name} messages"
    for original, echoed in zip(sent, received):
        assert _messages_equal(original, echoed), f"{name} changed in transit:\n{original}\n{echoed}"
    # The random fill must not be trivial: a field left at its default would hide a bug.
    assert sent[0] != msg_type()
