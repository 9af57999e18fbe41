"""The numpy CDR codec of nav_msgs/Odometry (ground truth, the estimator's /odom) agrees
with rclpy, bit for bit.

For several lengths of both frame strings (they decide the padding before the float64
block): rclpy decodes our bytes to the message ``conversions`` builds from the same
record, and our decode of rclpy's bytes gives what ``conversions`` gives from rclpy's
decode.  Bytes that are not such a message raise ``CdrLayoutError`` and nothing else.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the ROS environment (run via scripts/test.py)")

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from go2_common import conversions as cv  # noqa: E402
from go2_common.fast_cdr import (CdrLayoutError, decode_ground_truth,  # noqa: E402
                                 encode_estimate_odometry, encode_ground_truth, encode_odometry)
from go2_common.rotations import rpy_to_quaternion  # noqa: E402
from go2_common.types import EstimatedStateData, GroundTruthData  # noqa: E402

RNG = np.random.default_rng(5)
FRAME_IDS = ["", "b", "odom", "base_link", "world_frame", "a_much_longer_frame_id_x"]


def _truth(stamp=12.346) -> GroundTruthData:
    return GroundTruthData(tick=0, stamp=stamp, position=RNG.normal(size=3),
                           quaternion=rpy_to_quaternion(RNG.normal(size=3)),
                           linear_velocity_world=RNG.normal(size=3), angular_velocity_body=RNG.normal(size=3))


def _fields(msg: Odometry) -> tuple:
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    t = msg.twist.twist
    return ((msg.header.stamp.sec, msg.header.stamp.nanosec), msg.header.frame_id, msg.child_frame_id,
            (p.x, p.y, p.z), (o.x, o.y, o.z, o.w), tuple(msg.pose.covariance),
            (t.linear.x, t.linear.y, t.linear.z), (t.angular.x, t.angular.y, t.angular.z),
            tuple(msg.twist.covariance))


@pytest.mark.parametrize("frame_id", FRAME_IDS)
@pytest.mark.parametrize("child_frame_id", FRAME_IDS)
def test_odometry_bytes_decode_in_rclpy(frame_id, child_frame_id):
    pose_cov, twist_cov = RNG.normal(size=36), RNG.normal(size=36)
    raw = encode_odometry(3.25, [1, 2, 3], [0.5, 0.5, -0.5, 0.5], [4, 5, 6], [7, 8, 9],
                          pose_covariance=pose_cov, twist_covariance=twist_cov,
                          frame_id=frame_id, child_frame_id=child_frame_id)
    msg = deserialize_message(raw, Odometry)
    assert _fields(msg) == ((3, 250_000_000), frame_id, child_frame_id, (1.0, 2.0, 3.0),
                            (0.5, -0.5, 0.5, 0.5), tuple(pose_cov), (4.0, 5.0, 6.0),
                            (7.0, 8.0, 9.0), tuple(twist_cov))
    assert len(raw) == len(serialize_message(msg))  # (padding bytes may differ: Fast CDR leaves them)


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_ground_truth_matches_conversions(frame_id):
    data = _truth()
    slow = cv.ground_truth_to_odometry(data)
    slow.header.frame_id = frame_id
    assert _fields(deserialize_message(encode_ground_truth(data, frame_id), Odometry)) == _fields(slow)
    ours = decode_ground_truth(serialize_message(slow), tick=7)
    theirs = cv.odometry_to_ground_truth(slow, tick=7)
    assert ours.tick == 7 and ours.stamp == theirs.stamp
    for name in ("position", "quaternion", "linear_velocity_world", "angular_velocity_body"):
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name), strict=True)


def test_estimate_odometry_matches_conversions():
    data = EstimatedStateData(
        tick=5, stamp=1.5, position=RNG.normal(size=3), quaternion=rpy_to_quaternion(RNG.normal(size=3)),
        rpy=RNG.normal(size=3), linear_velocity_world=RNG.normal(size=3),
        linear_velocity_body=RNG.normal(size=3), angular_velocity_body=RNG.normal(size=3),
        angular_velocity_world=RNG.normal(size=3), foot_positions_world=RNG.normal(size=(4, 3)),
        contact_probability=RNG.uniform(0, 1, 4), covariance_diagonal=RNG.uniform(0, 1e-2, 18),
        joint_positions=RNG.normal(size=12))
    assert _fields(deserialize_message(encode_estimate_odometry(data), Odometry)) == \
        _fields(cv.estimated_state_to_odometry(data))


def test_not_an_odometry_raises_layout_error():
    good = encode_ground_truth(_truth())
    bad = [b"", good[:20], good[:-8], good + b"\x00" * 8, b"\x01" + good[1:],
           good[:12] + b"\xff\xff\x00\x00" + good[16:]]
    for raw in bad:
        with pytest.raises(CdrLayoutError):
            decode_ground_truth(raw)
    for _ in range(200):  # random garbage: a layout error or (rarely) some decoded values
        raw = bytes(RNG.integers(0, 256, int(RNG.integers(0, 800)), dtype=np.uint8))
        try:
            decode_ground_truth(raw)
        except CdrLayoutError:
            pass
