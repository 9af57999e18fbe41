"""The numpy CDR codec of LowState/LowCmd agrees with rclpy's serializer.

Byte equality is not checkable: Fast CDR leaves alignment padding uninitialised,
so the tests compare what rclpy decodes from our bytes with the original message,
and what we decode from rclpy's bytes with what rclpy decodes.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from go2_common import conversions as cv  # noqa: E402
from go2_common.fast_cdr import (CdrLayoutError, decode_lowcmd, decode_lowstate,  # noqa: E402
                                 encode_lowcmd, encode_lowstate, read_lowstate_tick)
from go2_common.rotations import rpy_to_quaternion  # noqa: E402
from go2_common.types import LowStateData, MotorCommand  # noqa: E402
from go2_msgs.msg import LowCmd, LowState  # noqa: E402

RNG = np.random.default_rng(3)
FRAME_IDS = ["", "b", "base", "base_link", "a_much_longer_frame_id_x"]


def _lowstate(tick=123456789, stamp=12.346) -> LowStateData:
    return LowStateData(tick=tick, stamp=stamp, q=RNG.normal(size=12), dq=RNG.normal(size=12),
                        ddq=RNG.normal(size=12), tau_est=RNG.normal(size=12),
                        quaternion=rpy_to_quaternion(RNG.normal(size=3)),
                        gyroscope=RNG.normal(size=3), accelerometer=RNG.normal(size=3),
                        rpy=RNG.normal(size=3), foot_force=RNG.uniform(0, 100, 4),
                        motor_mode=RNG.integers(0, 2, 12))


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_lowstate_encoding_decodes_to_the_same_message(frame_id):
    data = _lowstate()
    msg = cv.lowstate_to_msg(data)
    msg.header.frame_id = frame_id
    # (float32 fields of a Python message hold unrounded floats: compare decoded with decoded)
    expected = deserialize_message(serialize_message(msg), LowState)
    assert deserialize_message(encode_lowstate(data, frame_id), LowState) == expected


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_lowstate_decode_equals_rclpy(frame_id):
    msg = cv.lowstate_to_msg(_lowstate())
    msg.header.frame_id = frame_id
    raw = serialize_message(msg)
    fast = decode_lowstate(raw)
    slow = cv.lowstate_from_msg(deserialize_message(raw, LowState))
    assert fast.tick == slow.tick and fast.stamp == pytest.approx(slow.stamp, abs=1e-12)
    for name in ("q", "dq", "ddq", "tau_est", "motor_mode", "quaternion", "gyroscope",
                 "accelerometer", "rpy", "foot_force"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_lowstate_tick_peek_agrees_with_rclpy_and_checks_the_length(frame_id):
    msg = cv.lowstate_to_msg(_lowstate(tick=2**40 + 17))
    msg.header.frame_id = frame_id
    raw = serialize_message(msg)
    assert read_lowstate_tick(raw) == 2**40 + 17 == deserialize_message(raw, LowState).tick
    # What decode_lowstate refuses, the peek refuses too.
    for bad in (raw[:-4], raw + b"\x00" * 4, raw[:12]):
        with pytest.raises(CdrLayoutError):
            decode_lowstate(bad)
        with pytest.raises(CdrLayoutError):
            read_lowstate_tick(bad)


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_lowcmd_encode_and_decode_agree_with_rclpy(frame_id):
    cmd = MotorCommand(q=RNG.normal(size=12), dq=RNG.normal(size=12), kp=RNG.uniform(0, 50, 12),
                       kd=RNG.uniform(0, 2, 12), tau=RNG.normal(size=12),
                       mode=RNG.integers(0, 2, 12), tick=2**40 + 3, stamp=1.5)
    msg = cv.motor_command_to_lowcmd(cmd)
    msg.header.frame_id = frame_id
    raw = serialize_message(msg)
    assert deserialize_message(encode_lowcmd(cmd, frame_id), LowCmd) == deserialize_message(raw, LowCmd)
    fast, slow = decode_lowcmd(raw), cv.lowcmd_to_motor_command(deserialize_message(raw, LowCmd))
    assert (fast.tick, fast.stamp) == (slow.tick, slow.stamp)
    for name in ("q", "dq", "kp", "kd", "tau", "mode"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name), err_msg=name)


def test_malformed_bytes_raise_layout_error():
    raw = encode_lowcmd(MotorCommand())
    assert decode_lowcmd(raw + b"\x00\x00").tick == 0  # middleware padding to 4 bytes is fine
    for bad in (b"", raw[:-1], raw + b"\x00" * 4, b"\x01\x00\x00\x00" + raw[4:],
                serialize_message(cv.lowstate_to_msg(_lowstate()))):
        with pytest.raises(CdrLayoutError):
            decode_lowcmd(bad)
    with pytest.raises(CdrLayoutError):
        decode_lowstate(raw)


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_partial_reads_of_stamp_and_mpc_status(frame_id):
    from go2_common.fast_cdr import read_mpc_output_status, read_stamp
    from go2_common.types import MpcOutputData

    data = MpcOutputData(tick=777, stamp=1.554, tau_ff=RNG.normal(size=12), q_ref=RNG.normal(size=12),
                         solve_time_ms=0.6125, iterations=17, status=3, command_clamped=True)
    msg = cv.mpc_output_to_msg(data)
    msg.header.frame_id = frame_id
    raw = serialize_message(msg)
    assert read_stamp(raw) == pytest.approx(1.554, abs=1e-9)
    assert read_mpc_output_status(raw) == (777, 0.6125, 17, 3, True)


def test_mpc_status_read_through_middleware_end_padding():
    """rmw_fastrtps pads a sample to a multiple of 4 bytes (698 -> 700 seen live)."""
    from go2_common.fast_cdr import read_mpc_output_status
    from go2_common.types import MpcOutputData

    raw = serialize_message(cv.mpc_output_to_msg(MpcOutputData(
        tick=5, stamp=0.01, tau_ff=np.zeros(12), q_ref=np.zeros(12), solve_time_ms=1.25,
        iterations=9, status=1)))
    for padding in (b"", b"\x00", b"\x00\x00", b"\x00\x00\x00"):
        assert read_mpc_output_status(raw + padding) == (5, 1.25, 9, 1, False)
    with pytest.raises(CdrLayoutError):
        read_mpc_output_status(raw + b"\x00" * 4)
