"""Fast CDR encoding/decoding of the two hot 500 Hz messages, LowState and LowCmd.

Why: rclpy turns a LowState or LowCmd (12 nested motor structs) into Python
objects at ~75-90 us per message and back at ~100 us, several times per tick in
every node.  These messages have a fixed layout apart from the header's
``frame_id`` string, so the serialized bytes (what ``raw=True`` subscriptions
deliver and what ``Publisher.publish(bytes)`` sends) can be read and written
with one numpy structured view, in a few microseconds, straight to and from the
records of ``go2_common.types``.

Format: ROS 2 CDR (XCDR1, little endian): a 4-byte encapsulation header
``00 01 00 00``, then the fields in .msg order, each aligned to its size
relative to the first byte after the encapsulation header (padding is
written as zeros; Fast CDR leaves it uninitialised, so bytes may differ there).
The tests check, for several frame_id lengths, that rclpy decodes our bytes to
the original message and that we decode rclpy's bytes to the same values.

Anything that does not match the expected layout raises ``CdrLayoutError``;
callers treat that as an invalid message (counted and logged), never a crash.
"""

from __future__ import annotations

import struct

import numpy as np

from go2_common import constants as C
from go2_common.types import LowStateData, MotorCommand

_ENCAPSULATION_LE = b"\x00\x01\x00\x00"

#: MotorCmd: uint8 mode, 3 bytes padding, float32 q, dq, tau, kp, kd (24 bytes).
MOTOR_CMD_DTYPE = np.dtype({"names": ["mode", "q", "dq", "tau", "kp", "kd"],
                            "formats": ["u1", "<f4", "<f4", "<f4", "<f4", "<f4"],
                            "offsets": [0, 4, 8, 12, 16, 20], "itemsize": 24})
#: MotorState: uint8 mode, padding, float32 q, dq, ddq, tau_est (20 bytes).
MOTOR_STATE_DTYPE = np.dtype({"names": ["mode", "q", "dq", "ddq", "tau_est"],
                              "formats": ["u1", "<f4", "<f4", "<f4", "<f4"],
                              "offsets": [0, 4, 8, 12, 16], "itemsize": 20})
#: IMUState (13 float32) followed by LowState.foot_force (4 float32).
_IMU_AND_FEET_FLOATS = 13 + 4


class CdrLayoutError(ValueError):
    """The bytes are not a LowState/LowCmd in the expected CDR layout."""


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _read_header(buf: bytes) -> tuple[float, int]:
    """(stamp seconds, payload offset after the header and the 8-byte aligned tick)."""
    if len(buf) < 16 or buf[:2] != _ENCAPSULATION_LE[:2] or buf[2] != 0:
        raise CdrLayoutError("not little-endian CDR")
    sec, nanosec, length = struct.unpack_from("<iII", buf, 4)
    if length > 256:
        raise CdrLayoutError(f"frame_id of {length} bytes")
    tick_offset = _align(12 + length, 8)
    return sec + nanosec * 1e-9, tick_offset


def _header_bytes(stamp: float, frame_id: bytes) -> bytes:
    nanoseconds = int(round(stamp * 1e9))
    raw = struct.pack("<iII", nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000,
                      len(frame_id) + 1) + frame_id + b"\x00"
    return raw + b"\x00" * (_align(len(raw), 8) - len(raw))


# ----------------------------------------------------------------------------- LowCmd


def decode_lowcmd(buf: bytes) -> MotorCommand:
    """Serialized go2_msgs/LowCmd -> MotorCommand (float64 arrays, not validated)."""
    stamp, tick_offset = _read_header(buf)
    motors_offset = tick_offset + 8
    expected = 4 + motors_offset + C.NUM_JOINTS * MOTOR_CMD_DTYPE.itemsize
    if not expected <= len(buf) < expected + 4:  # the middleware may pad to 4 bytes
        raise CdrLayoutError(f"LowCmd of {len(buf)} bytes (expected {expected})")
    (tick,) = struct.unpack_from("<Q", buf, 4 + tick_offset)
    motors = np.frombuffer(buf, MOTOR_CMD_DTYPE, C.NUM_JOINTS, 4 + motors_offset)
    return MotorCommand(q=motors["q"].astype(float), dq=motors["dq"].astype(float),
                        kp=motors["kp"].astype(float), kd=motors["kd"].astype(float),
                        tau=motors["tau"].astype(float), mode=motors["mode"].astype(int),
                        tick=int(tick), stamp=stamp)


def encode_lowcmd(cmd: MotorCommand, frame_id: str = "base") -> bytes:
    """MotorCommand -> serialized go2_msgs/LowCmd (decodes like rclpy's serialize_message output)."""
    motors = np.zeros(C.NUM_JOINTS, MOTOR_CMD_DTYPE)
    for name in ("q", "dq", "tau", "kp", "kd"):
        motors[name] = getattr(cmd, name)
    motors["mode"] = cmd.mode
    return b"".join((_ENCAPSULATION_LE, _header_bytes(cmd.stamp, frame_id.encode()),
                     struct.pack("<Q", int(cmd.tick)), motors.tobytes()))


# ----------------------------------------------------------------------------- LowState


def decode_lowstate(buf: bytes) -> LowStateData:
    """Serialized go2_msgs/LowState -> LowStateData (float64 arrays)."""
    stamp, tick_offset = _read_header(buf)
    motors_offset = tick_offset + 8
    floats_offset = motors_offset + C.NUM_JOINTS * MOTOR_STATE_DTYPE.itemsize
    expected = 4 + floats_offset + 4 * _IMU_AND_FEET_FLOATS
    if not expected <= len(buf) < expected + 4:  # the middleware may pad to 4 bytes
        raise CdrLayoutError(f"LowState of {len(buf)} bytes (expected {expected})")
    (tick,) = struct.unpack_from("<Q", buf, 4 + tick_offset)
    motors = np.frombuffer(buf, MOTOR_STATE_DTYPE, C.NUM_JOINTS, 4 + motors_offset)
    floats = np.frombuffer(buf, "<f4", _IMU_AND_FEET_FLOATS, 4 + floats_offset).astype(float)
    return LowStateData(
        tick=int(tick), stamp=stamp,
        q=motors["q"].astype(float), dq=motors["dq"].astype(float),
        ddq=motors["ddq"].astype(float), tau_est=motors["tau_est"].astype(float),
        motor_mode=motors["mode"].astype(int),
        quaternion=floats[0:4], gyroscope=floats[4:7], accelerometer=floats[7:10],
        rpy=floats[10:13], foot_force=floats[13:17])


def encode_lowstate(data: LowStateData, frame_id: str = "base") -> bytes:
    """LowStateData -> serialized go2_msgs/LowState (decodes like rclpy's serialize_message output)."""
    motors = np.zeros(C.NUM_JOINTS, MOTOR_STATE_DTYPE)
    motors["q"], motors["dq"] = data.q, data.dq
    if data.ddq is not None:
        motors["ddq"] = data.ddq
    if data.tau_est is not None:
        motors["tau_est"] = data.tau_est
    motors["mode"] = 1 if data.motor_mode is None else data.motor_mode
    floats = np.zeros(_IMU_AND_FEET_FLOATS, "<f4")
    floats[0:4], floats[4:7], floats[7:10] = data.quaternion, data.gyroscope, data.accelerometer
    if data.rpy is not None:
        floats[10:13] = data.rpy
    if data.foot_force is not None:
        floats[13:17] = data.foot_force
    return b"".join((_ENCAPSULATION_LE, _header_bytes(data.stamp, frame_id.encode()),
                     struct.pack("<Q", int(data.tick)), motors.tobytes(), floats.tobytes()))


# ----------------------------------------------------------------------------- partial reads

#: Bytes of go2_msgs/MpcOutput after its header: tick 8, grf/tau_ff/q_ref/dq_ref 4 x 96,
#: contact and phase_time_left 2 x 32, foot_position_ref 96, Pose 56, Twist 48,
#: solve_time_ms 8, iterations 4, status 1, command_clamped 1.
_MPC_OUTPUT_BODY_BYTES = 8 + 4 * 96 + 2 * 32 + 96 + 56 + 48 + 8 + 4 + 1 + 1


def read_stamp(buf: bytes) -> float:
    """``header.stamp`` (s) of any serialized message that starts with a std_msgs/Header."""
    return _read_header(buf)[0]


def read_mpc_output_status(buf: bytes) -> tuple[int, float, int, int, bool]:
    """(tick, solve_time_ms, iterations, status, command_clamped) of a serialized
    go2_msgs/MpcOutput, without decoding the rest.

    After the header everything in MpcOutput has a fixed size (``_MPC_OUTPUT_BODY_BYTES``,
    tick to command_clamped); it ends with ``float64 solve_time_ms, uint32 iterations,
    uint8 status, bool command_clamped``, the last 14 of those bytes.  The middleware
    may pad a sample to a multiple of 4 bytes, so the end is computed, not taken from
    the buffer length.
    """
    _, tick_offset = _read_header(buf)
    end = 4 + tick_offset + _MPC_OUTPUT_BODY_BYTES
    if not end <= len(buf) < end + 4:
        raise CdrLayoutError(f"MpcOutput of {len(buf)} bytes (expected {end})")
    (tick,) = struct.unpack_from("<Q", buf, 4 + tick_offset)
    solve_ms, iterations, status, clamped = struct.unpack_from("<dIBB", buf, end - 14)
    return int(tick), solve_ms, int(iterations), int(status), bool(clamped)
