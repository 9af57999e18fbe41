"""The Go2's own interface (``go2_common.unitree_interface``) against independent references:

- the C struct layout against ``ctypes`` (the platform's C layout rules), structs written
  out here by hand from unitree_sdk2's IDL, and the sizes unitree_sdk2 states (LowCmd_ 812
  bytes, LowState_ 1180);
- the CRC against ``crcmod``'s CRC-32/MPEG-2 (a separate implementation) over those
  ctypes bytes, and against the published check value;
- the wire bytes against rclpy's serializer (Fast DDS' typesupport for ``unitree_go``).
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

pytest.importorskip("unitree_go.msg", reason="needs the ROS environment (run via scripts/test.py)")
crcmod_predefined = pytest.importorskip("crcmod.predefined")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from unitree_go.msg import LowCmd, LowState  # noqa: E402

from go2_common import unitree_interface as U  # noqa: E402
from go2_common.rotations import rpy_to_quaternion  # noqa: E402
from go2_common.types import LowStateData, MotorCommand  # noqa: E402
from unitree_reference import CLowCmd, CLowState, c_struct_of, fill_random, reference_crc  # noqa: E402

RNG = np.random.default_rng(7)
CRC_MPEG2 = crcmod_predefined.mkCrcFun("crc-32-mpeg")

def test_crc_check_value_and_random_bytes():
    assert U.crc32_mpeg2(b"123456789") == 0x0376E6E7  # the catalogue's check value
    for n in (0, 1, 7, 808):
        data = RNG.integers(0, 256, n, dtype=np.uint8).tobytes()
        assert U.crc32_mpeg2(data) == CRC_MPEG2(data)


def test_sizes_are_unitree_sdk2s():
    assert ctypes.sizeof(CLowCmd) == 812 and ctypes.sizeof(CLowState) == 1180
    assert U.layout("LowCmd", "c").size == 812
    assert U.layout("LowState", "c").size == 1180
    assert U.layout("LowCmd", "xcdr1").size == 808  # the wire has no padding after the structs


@pytest.mark.parametrize("name,ros_cls,c_cls", [("LowCmd", LowCmd, CLowCmd), ("LowState", LowState, CLowState)])
def test_c_struct_bytes_and_crc_match_ctypes_and_crcmod(name, ros_cls, c_cls):
    for _ in range(20):
        msg, c_struct = ros_cls(), c_cls()
        fill_random(msg, c_struct, RNG)
        wire = serialize_message(msg)
        ours = U.layout(name, "xcdr1").convert(wire[4:], U.layout(name, "c"))
        c_bytes = bytes(c_struct)
        # ctypes zero-fills padding, as convert does.
        assert ours == c_bytes
        assert U.message_crc(wire[4:], name) == reference_crc(c_bytes)


def test_encoded_lowcmd_is_what_rclpy_reads_with_a_valid_crc():
    cmd = MotorCommand(q=RNG.normal(size=12), dq=RNG.normal(size=12), kp=RNG.uniform(0, 60, 12),
                       kd=RNG.uniform(0, 5, 12), tau=RNG.normal(size=12), mode=RNG.integers(0, 2, 12))
    raw = U.encode_lowcmd(cmd)
    msg = deserialize_message(raw, LowCmd)
    assert list(msg.head) == [0xFE, 0xEF] and msg.level_flag == 0xFF
    for i in range(12):
        m = msg.motor_cmd[i]
        np.testing.assert_allclose([m.q, m.dq, m.kp, m.kd, m.tau],
                                   [cmd.q[i], cmd.dq[i], cmd.kp[i], cmd.kd[i], cmd.tau[i]], rtol=1e-6)
        assert m.mode == cmd.mode[i]
    for m in msg.motor_cmd[12:]:  # unused slots: servo mode, no targets, no gains
        assert m.mode == 1 and m.q == pytest.approx(U.POS_STOP_F, rel=1e-6)
        assert m.dq == pytest.approx(U.VEL_STOP_F) and m.kp == 0 and m.kd == 0 and m.tau == 0
    c_struct = c_struct_of(msg, CLowCmd)
    assert msg.crc == reference_crc(bytes(c_struct))
    back = U.decode_lowcmd(serialize_message(msg))
    np.testing.assert_allclose(back.q, cmd.q, rtol=1e-6)
    np.testing.assert_array_equal(back.mode, cmd.mode)


def test_lowcmd_with_a_wrong_crc_or_head_is_refused():
    raw = bytearray(U.encode_lowcmd(MotorCommand.damping(2.0)))
    U.decode_lowcmd(bytes(raw))
    raw[-1] ^= 0x01
    with pytest.raises(U.UnitreeCrcError):
        U.decode_lowcmd(bytes(raw))
    raw[-1] ^= 0x01
    raw[4] = 0x00
    with pytest.raises(U.UnitreeFrameError, match="head"):
        U.decode_lowcmd(bytes(raw), check_crc=False)
    with pytest.raises(U.UnitreeFrameError, match="payload bytes"):
        U.decode_lowcmd(bytes(raw[:-8]))
    with pytest.raises(U.UnitreeFrameError):
        U.decode_lowcmd(b"\x00\x00")


def test_stop_values_switch_their_term_off():
    msg = LowCmd()
    msg.head = [0xFE, 0xEF]
    msg.motor_cmd[0].mode = 1
    msg.motor_cmd[0].q, msg.motor_cmd[0].kp = U.POS_STOP_F, 30.0
    msg.motor_cmd[0].dq, msg.motor_cmd[0].kd = 1.5, 2.0
    msg.motor_cmd[1].q, msg.motor_cmd[1].kp = 0.7, 30.0
    msg.motor_cmd[1].dq, msg.motor_cmd[1].kd = U.VEL_STOP_F, 2.0
    cmd = U.decode_lowcmd(serialize_message(msg), check_crc=False)
    assert cmd.kp[0] == 0 and cmd.q[0] == 0 and cmd.kd[0] == 2.0 and cmd.dq[0] == 1.5
    assert cmd.kp[1] == 30.0 and cmd.q[1] == pytest.approx(0.7) and cmd.kd[1] == 0 and cmd.dq[1] == 0


def _lowstate_data() -> LowStateData:
    return LowStateData(tick=0, stamp=0.0, q=RNG.normal(size=12), dq=RNG.normal(size=12),
                        ddq=RNG.normal(size=12), tau_est=RNG.normal(size=12),
                        quaternion=rpy_to_quaternion(RNG.normal(scale=0.2, size=3)),
                        gyroscope=RNG.normal(size=3), accelerometer=RNG.normal(size=3),
                        rpy=RNG.normal(size=3), motor_mode=np.ones(12, int))


def test_lowstate_round_trip_through_rclpy():
    data = _lowstate_data()
    raw = U.encode_lowstate(data, tick_ms=123456)
    msg = deserialize_message(raw, LowState)
    assert msg.tick == 123456 and list(msg.foot_force) == [0, 0, 0, 0]
    np.testing.assert_allclose([m.q for m in msg.motor_state[:12]], data.q, rtol=1e-6)
    np.testing.assert_allclose(msg.imu_state.quaternion, data.quaternion, rtol=1e-6)
    back = U.decode_lowstate(serialize_message(msg), tick=5, stamp=1.25)
    assert back.tick == 5 and back.stamp == 1.25 and back.foot_force is None
    for name in ("q", "dq", "ddq", "tau_est", "quaternion", "gyroscope", "accelerometer", "rpy"):
        np.testing.assert_allclose(getattr(back, name), getattr(data, name), rtol=1e-6, atol=1e-7)


def test_lowstate_crc_checked_only_where_filled_in():
    msg = deserialize_message(U.encode_lowstate(_lowstate_data()), LowState)
    msg.crc ^= 0x10
    with pytest.raises(U.UnitreeCrcError):
        U.decode_lowstate(serialize_message(msg), tick=0, stamp=0.0)
    msg.crc = 0  # Unitree's simulator leaves it 0 ...
    U.decode_lowstate(serialize_message(msg), tick=0, stamp=0.0)
    msg.head = [0, 0]  # ... and the head (seen from unitree_mujoco's simulate_python)
    U.decode_lowstate(serialize_message(msg), tick=0, stamp=0.0)
