"""Fast CDR encoding/decoding of the hot 500 Hz messages: LowState, LowCmd, MpcOutput,
EstimatedState (and the 50 Hz PolicyAction), and of nav_msgs/Odometry for ground truth
(the bridge's /sim/ground_truth, 100 Hz) and the estimator's /odom.

Why: rclpy turns a LowState or LowCmd (12 nested motor structs) into Python
objects at ~75-90 us per message and back at ~100 us, several times per tick in
every node; MpcOutput and EstimatedState (nested geometry_msgs Pose / Twist /
Vector3) cost about as much.  These messages have a fixed layout apart from the
header's ``frame_id`` string, so the serialized bytes (what ``raw=True``
subscriptions deliver and what ``Publisher.publish(bytes)`` sends) can be read
and written with one numpy view, in a few microseconds, straight to and from
the records of ``go2_common.types``.  The conversions are those of
``go2_common.conversions`` (e.g. MpcOutput's reference base orientation travels
as a quaternion made by ``rpy_to_quaternion`` and comes back through
``quaternion_to_rpy``), so a record decodes to the same values either way.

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

import importlib
import struct

import numpy as np

from go2_common import constants as C
from go2_common.names import BASE_FRAME, GROUND_TRUTH_BASE_FRAME, ODOM_FRAME, WORLD_FRAME
from go2_common.rotations import quaternion_to_rotation_matrix, quaternion_to_rpy, rpy_to_quaternion
from go2_common.types import (EstimatedStateData, GroundTruthData, LowStateData, MotorCommand,
                              MpcOutputData, PolicyActionData)
from go2_msgs.msg import EstimatedState, MpcOutput, PolicyAction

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
#: LowState after its header: uint64 tick, 12 MotorState, float32 IMU and foot forces.
_LOWSTATE_BODY_BYTES = 8 + C.NUM_JOINTS * MOTOR_STATE_DTYPE.itemsize + 4 * _IMU_AND_FEET_FLOATS


class CdrLayoutError(ValueError):
    """The bytes are not the expected message in the expected CDR layout."""


def _align(offset: int, size: int) -> int:
    return (offset + size - 1) // size * size


def _read_header(buf: bytes) -> tuple[float, int]:
    """(stamp seconds, payload offset after the header and the 8-byte aligned tick)."""
    if len(buf) < 16 or buf[:2] != _ENCAPSULATION_LE[:2] or buf[2] != 0:
        raise CdrLayoutError("not little-endian CDR")
    sec, nanosec, length = struct.unpack_from("<iII", buf, 4)
    if not 1 <= length <= 256:  # a CDR string's length counts its terminating NUL
        raise CdrLayoutError(f"frame_id of {length} bytes")
    if len(buf) < 16 + length or buf[15 + length] != 0:
        raise CdrLayoutError("frame_id not NUL-terminated")
    tick_offset = _align(12 + length, 8)
    return sec + nanosec * 1e-9, tick_offset


def _body_start(buf: bytes, body_bytes: int, name: str) -> tuple[float, int]:
    """(stamp s, index in ``buf`` of the uint64 tick) of a message whose header is followed
    by ``body_bytes`` of fixed layout (tick included); checks the length.  The middleware may
    pad a sample to a multiple of 4 bytes, so up to 3 bytes more are accepted."""
    stamp, tick_offset = _read_header(buf)
    start = 4 + tick_offset
    end = start + body_bytes
    if not end <= len(buf) < end + 4:
        raise CdrLayoutError(f"{name} of {len(buf)} bytes (expected {end})")
    return stamp, start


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


def encode_lowcmd(cmd: MotorCommand, frame_id: str = BASE_FRAME) -> bytes:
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


def encode_lowstate(data: LowStateData, frame_id: str = BASE_FRAME) -> bytes:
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


# ----------------------------------------------------------------------------- float64 bodies
#
# MpcOutput, EstimatedState and PolicyAction are, after the header, a uint64 tick and a
# run of float64 (geometry_msgs Pose = position x, y, z + orientation x, y, z, w; Twist =
# linear + angular Vector3; Vector3 = x, y, z: all float64, no padding between them), and
# for MpcOutput a uint32, a uint8 and a bool at the end.  The tick sits at an offset that
# is a multiple of 8 after the encapsulation header, so no padding follows it either.
#
# Where each field sits in that run is read from the generated message classes (the .msg
# files are the one home of the layout), not written down here: ``FloatRun``.

#: Struct codes of the fixed-size fields that may follow the float64 run.
_TAIL_CODES = {"uint32": "I", "uint8": "B", "boolean": "?", "int32": "i"}


def _float_count(type_name: str) -> int | None:
    """float64 in a field of ``type_name`` ('double', 'double[12]', 'geometry_msgs/Pose');
    None where the field is not made of float64 alone."""
    if type_name == "double":
        return 1
    if type_name.startswith("double[") and type_name.endswith("]"):
        return int(type_name[7:-1])
    if "/" in type_name and "<" not in type_name and "[" not in type_name:
        package, name = type_name.split("/")
        cls = getattr(importlib.import_module(f"{package}.msg"), name)
        counts = [_float_count(t) for t in cls.get_fields_and_field_types().values()]
        return None if any(c is None for c in counts) else sum(counts)
    return None


class FloatRun:
    """Layout of a message that is a header, a uint64 ``tick``, a run of float64 fields and
    a few fixed-size fields (``tail``), from its generated class: ``self[name]`` is the
    slice of field ``name`` in the float64 run, ``floats`` its length, ``tail`` the
    ``struct.Struct`` of the fields after it, ``body_bytes`` tick to the end."""

    def __init__(self, msg_class) -> None:
        fields = list(msg_class.get_fields_and_field_types().items())
        if [f[0] for f in fields[:2]] != ["header", "tick"] or fields[1][1] != "uint64":
            raise CdrLayoutError(f"{msg_class.__name__} does not start with header, uint64 tick")
        self.slices: dict[str, slice] = {}
        offset, rest = 0, fields[2:]
        while rest and (count := _float_count(rest[0][1])) is not None:
            self.slices[rest[0][0]] = slice(offset, offset + count)
            offset += count
            rest = rest[1:]
        try:
            codes = "".join(_TAIL_CODES[t] for _, t in rest)
        except KeyError as exc:
            raise CdrLayoutError(f"{msg_class.__name__}: no fixed layout for field type {exc}") from None
        # Fields in decreasing size need no padding after the 8-aligned run.
        sizes = [struct.calcsize(c) for c in codes]
        if sizes != sorted(sizes, reverse=True):
            raise CdrLayoutError(f"{msg_class.__name__}: tail {codes!r} would need padding")
        self.tail_fields = tuple(name for name, _ in rest)
        self.tail = struct.Struct("<" + codes)
        self.floats = offset
        self.body_bytes = 8 + 8 * offset + self.tail.size

    def __getitem__(self, name: str) -> slice:
        return self.slices[name]

    def sub(self, name: str, start: int, stop: int) -> slice:
        """Part ``[start, stop)`` of field ``name`` (e.g. a Pose's orientation: 3, 7)."""
        whole = self.slices[name]
        if not 0 <= start < stop <= whole.stop - whole.start:
            raise IndexError(f"{name}[{start}:{stop}]")
        return slice(whole.start + start, whole.start + stop)


def _f64(value, size: int) -> np.ndarray:
    """``value`` as ``size`` float64 (raises ValueError on another number of elements)."""
    return np.asarray(value, dtype=float).reshape(size)


def _floats(buf: bytes, start: int, count: int) -> np.ndarray:
    """``count`` float64 after the tick at ``start``, as a fresh (aligned, writeable) array."""
    return np.frombuffer(buf, "<f8", count, start + 8).copy()


def _message(stamp: float, frame_id: str, tick: int, floats: np.ndarray, tail: bytes = b"") -> bytes:
    return b"".join((_ENCAPSULATION_LE, _header_bytes(stamp, frame_id.encode()),
                     struct.pack("<Q", int(tick)), floats.astype("<f8", copy=False).tobytes(), tail))


# ----------------------------------------------------------------------------- MpcOutput

_MPC = FloatRun(MpcOutput)
_MPC_TAIL = _MPC.tail
_MPC_FLOATS = _MPC.floats
_MPC_GRF, _MPC_TAU, _MPC_QREF, _MPC_DQREF = _MPC["grf"], _MPC["tau_ff"], _MPC["q_ref"], _MPC["dq_ref"]
_MPC_CONTACT, _MPC_PHASE, _MPC_FOOT = _MPC["contact"], _MPC["phase_time_left"], _MPC["foot_position_ref"]
_MPC_POS, _MPC_QUAT_XYZW = _MPC.sub("base_pose_ref", 0, 3), _MPC.sub("base_pose_ref", 3, 7)
_MPC_LIN, _MPC_ANG = _MPC.sub("base_twist_ref", 0, 3), _MPC.sub("base_twist_ref", 3, 6)
_MPC_COMMAND, _MPC_SOLVE = _MPC["command"], _MPC["solve_time_ms"].start
#: w, x, y, z of a geometry_msgs quaternion stored x, y, z, w from index 0.
_WXYZ_FROM_XYZW = np.array([3, 0, 1, 2])
#: Bytes of go2_msgs/MpcOutput after its header: tick, the float64, uint32, uint8, bool.
_MPC_OUTPUT_BODY_BYTES = _MPC.body_bytes


def _rpy_or_nan(quat_wxyz: np.ndarray) -> np.ndarray:
    """``quaternion_to_rpy``; NaN for a zero or non-finite quaternion (which it refuses):
    the bytes are a well-formed message, its values are for the consumer to judge."""
    try:
        return quaternion_to_rpy(quat_wxyz)
    except ValueError:
        return np.full(3, np.nan)


def decode_mpc_output(buf: bytes) -> MpcOutputData:
    """Serialized go2_msgs/MpcOutput -> MpcOutputData, as ``conversions.mpc_output_from_msg``
    (float64 arrays; ``base_rpy_ref`` from the pose's quaternion, NaN where that quaternion
    is zero or not finite, where ``mpc_output_from_msg`` raises; values not validated)."""
    stamp, start = _body_start(buf, _MPC_OUTPUT_BODY_BYTES, "MpcOutput")
    (tick,) = struct.unpack_from("<Q", buf, start)
    f = _floats(buf, start, _MPC_FLOATS)
    iterations, status, clamped = _MPC_TAIL.unpack_from(buf, start + 8 + 8 * _MPC_FLOATS)
    return MpcOutputData(
        tick=int(tick), stamp=stamp,
        tau_ff=f[_MPC_TAU], q_ref=f[_MPC_QREF], dq_ref=f[_MPC_DQREF],
        grf=f[_MPC_GRF].reshape(4, 3), contact=f[_MPC_CONTACT], phase_time_left=f[_MPC_PHASE],
        foot_position_ref=f[_MPC_FOOT].reshape(4, 3), base_position_ref=f[_MPC_POS],
        base_rpy_ref=_rpy_or_nan(f[_MPC_QUAT_XYZW][_WXYZ_FROM_XYZW]),
        base_linear_velocity_ref=f[_MPC_LIN], base_angular_velocity_ref=f[_MPC_ANG],
        command=f[_MPC_COMMAND], solve_time_ms=float(f[_MPC_SOLVE]), iterations=int(iterations), status=int(status),
        command_clamped=bool(clamped))


def encode_mpc_output(data: MpcOutputData, frame_id: str = ODOM_FRAME) -> bytes:
    """MpcOutputData -> serialized go2_msgs/MpcOutput, as ``conversions.mpc_output_to_msg``
    (missing optional arrays are zeros; the base orientation is ``rpy_to_quaternion(base_rpy_ref)``)."""
    f = np.zeros(_MPC_FLOATS)
    if data.grf is not None:
        f[_MPC_GRF] = _f64(data.grf, 12)
    f[_MPC_TAU] = _f64(data.tau_ff, 12)
    f[_MPC_QREF] = _f64(data.q_ref, 12)
    if data.dq_ref is not None:
        f[_MPC_DQREF] = _f64(data.dq_ref, 12)
    if data.contact is not None:
        f[_MPC_CONTACT] = _f64(data.contact, 4)
    if data.phase_time_left is not None:
        f[_MPC_PHASE] = _f64(data.phase_time_left, 4)
    if data.foot_position_ref is not None:
        f[_MPC_FOOT] = _f64(data.foot_position_ref, 12)
    if data.base_position_ref is not None:
        f[_MPC_POS] = _f64(data.base_position_ref, 3)
    w, x, y, z = rpy_to_quaternion(np.zeros(3) if data.base_rpy_ref is None else data.base_rpy_ref)
    f[_MPC_QUAT_XYZW] = x, y, z, w
    if data.base_linear_velocity_ref is not None:
        f[_MPC_LIN] = _f64(data.base_linear_velocity_ref, 3)
    if data.base_angular_velocity_ref is not None:
        f[_MPC_ANG] = _f64(data.base_angular_velocity_ref, 3)
    if data.command is not None:
        f[_MPC_COMMAND] = _f64(data.command, 3)
    f[_MPC_SOLVE] = float(data.solve_time_ms)
    try:
        tail = _MPC_TAIL.pack(int(data.iterations), int(data.status), bool(data.command_clamped))
    except struct.error as exc:  # as rclpy's field checks: out of the uint32 / uint8 range
        raise ValueError(f"MpcOutput iterations {data.iterations} / status {data.status}: {exc}") from exc
    return _message(data.stamp, frame_id, data.tick, f, tail)


# ----------------------------------------------------------------------------- EstimatedState

_EST = FloatRun(EstimatedState)
_EST_FLOATS = _EST.floats
_EST_BODY_BYTES = _EST.body_bytes
_EST_POS, _EST_QUAT_XYZW, _EST_RPY = _EST.sub("pose", 0, 3), _EST.sub("pose", 3, 7), _EST["rpy"]
_EST_V_WORLD, _EST_V_BODY = _EST["linear_velocity_world"], _EST["linear_velocity_body"]
_EST_W_BODY, _EST_W_WORLD = _EST["angular_velocity_body"], _EST["angular_velocity_world"]
_EST_FEET, _EST_CONTACT = _EST["foot_positions"], _EST["contact_probability"]
_EST_COV, _EST_Q = _EST["covariance_diagonal"], _EST["joint_positions"]
_EST_LOCOMOTION_SINCE = _EST["locomotion_since"].start


def decode_estimated_state(buf: bytes) -> EstimatedStateData:
    """Serialized go2_msgs/EstimatedState -> EstimatedStateData, as
    ``conversions.estimated_state_from_msg`` (float64 arrays, quaternion w, x, y, z)."""
    stamp, start = _body_start(buf, _EST_BODY_BYTES, "EstimatedState")
    (tick,) = struct.unpack_from("<Q", buf, start)
    f = _floats(buf, start, _EST_FLOATS)
    return EstimatedStateData(
        tick=int(tick), stamp=stamp, position=f[_EST_POS],
        quaternion=f[_EST_QUAT_XYZW][_WXYZ_FROM_XYZW], rpy=f[_EST_RPY],
        linear_velocity_world=f[_EST_V_WORLD], linear_velocity_body=f[_EST_V_BODY],
        angular_velocity_body=f[_EST_W_BODY], angular_velocity_world=f[_EST_W_WORLD],
        foot_positions_world=f[_EST_FEET].reshape(4, 3), contact_probability=f[_EST_CONTACT],
        covariance_diagonal=f[_EST_COV], joint_positions=f[_EST_Q],
        locomotion_since=float(f[_EST_LOCOMOTION_SINCE]))


def encode_estimated_state(data: EstimatedStateData, frame_id: str = ODOM_FRAME) -> bytes:
    """EstimatedStateData -> serialized go2_msgs/EstimatedState, as ``conversions.estimated_state_to_msg``."""
    f = np.empty(_EST_FLOATS)
    f[_EST_POS] = _f64(data.position, 3)
    w, x, y, z = _f64(data.quaternion, 4)
    f[_EST_QUAT_XYZW] = x, y, z, w
    f[_EST_RPY] = _f64(data.rpy, 3)
    f[_EST_V_WORLD] = _f64(data.linear_velocity_world, 3)
    f[_EST_V_BODY] = _f64(data.linear_velocity_body, 3)
    f[_EST_W_BODY] = _f64(data.angular_velocity_body, 3)
    f[_EST_W_WORLD] = _f64(data.angular_velocity_world, 3)
    f[_EST_FEET] = _f64(data.foot_positions_world, 12)
    f[_EST_CONTACT] = _f64(data.contact_probability, 4)
    f[_EST_COV] = _f64(data.covariance_diagonal, 18)
    f[_EST_Q] = _f64(data.joint_positions, 12)
    f[_EST_LOCOMOTION_SINCE] = float(data.locomotion_since)
    return _message(data.stamp, frame_id, data.tick, f)


# ----------------------------------------------------------------------------- PolicyAction

_POLICY = FloatRun(PolicyAction)
_POLICY_FLOATS = _POLICY.floats
_POLICY_BODY_BYTES = _POLICY.body_bytes
_POLICY_ACTION, _POLICY_TIME = _POLICY["action"], _POLICY["inference_time_ms"].start


def decode_policy_action(buf: bytes) -> PolicyActionData:
    """Serialized go2_msgs/PolicyAction -> PolicyActionData, as ``conversions.policy_action_from_msg``."""
    stamp, start = _body_start(buf, _POLICY_BODY_BYTES, "PolicyAction")
    (tick,) = struct.unpack_from("<Q", buf, start)
    f = _floats(buf, start, _POLICY_FLOATS)
    return PolicyActionData(tick=int(tick), stamp=stamp, action=f[_POLICY_ACTION],
                            inference_time_ms=float(f[_POLICY_TIME]))


def encode_policy_action(data: PolicyActionData, frame_id: str = BASE_FRAME) -> bytes:
    """PolicyActionData -> serialized go2_msgs/PolicyAction, as ``conversions.policy_action_to_msg``."""
    f = np.empty(_POLICY_FLOATS)
    f[_POLICY_ACTION] = _f64(data.action, 12)
    f[_POLICY_TIME] = float(data.inference_time_ms)
    return _message(data.stamp, frame_id, data.tick, f)


# ----------------------------------------------------------------------------- Odometry

#: float64 of nav_msgs/Odometry after its two strings (header.frame_id, child_frame_id):
#: pose position 3, orientation x y z w, covariance 36; twist linear 3, angular 3,
#: covariance 36.
_ODOM_FLOATS = 3 + 4 + 36 + 3 + 3 + 36
_ODOM_POS, _ODOM_QUAT_XYZW, _ODOM_POSE_COV = slice(0, 3), slice(3, 7), slice(7, 43)
_ODOM_LIN, _ODOM_ANG, _ODOM_TWIST_COV = slice(43, 46), slice(46, 49), slice(49, 85)
#: Positions 3..6 of the float block take w, x, y, z from these indices of (w, x, y, z).
_XYZW_FROM_WXYZ = np.array([1, 2, 3, 0])


def _string_bytes(text: bytes) -> bytes:
    """A CDR string: uint32 length (with the NUL), the bytes, NUL (placed 4-aligned)."""
    return struct.pack("<I", len(text) + 1) + text + b"\x00"


def encode_odometry(stamp: float, position, quaternion_wxyz, linear, angular, *,
                    pose_covariance=None, twist_covariance=None, frame_id: str = ODOM_FRAME,
                    child_frame_id: str = BASE_FRAME) -> bytes:
    """A serialized nav_msgs/Odometry: pose (position m, orientation w, x, y, z) in
    ``frame_id``, twist (linear m/s, angular rad/s) in ``child_frame_id``; covariances
    (36,) row-major, zero when None."""
    nanoseconds = int(round(stamp * 1e9))
    head = struct.pack("<iI", nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000)
    head += _string_bytes(frame_id.encode())
    head += b"\x00" * (_align(len(head), 4) - len(head))
    head += _string_bytes(child_frame_id.encode())
    head += b"\x00" * (_align(len(head), 8) - len(head))
    f = np.zeros(_ODOM_FLOATS)
    f[_ODOM_POS] = _f64(position, 3)
    f[_ODOM_QUAT_XYZW] = _f64(quaternion_wxyz, 4)[_XYZW_FROM_WXYZ]
    f[_ODOM_LIN], f[_ODOM_ANG] = _f64(linear, 3), _f64(angular, 3)
    if pose_covariance is not None:
        f[_ODOM_POSE_COV] = _f64(pose_covariance, 36)
    if twist_covariance is not None:
        f[_ODOM_TWIST_COV] = _f64(twist_covariance, 36)
    return b"".join((_ENCAPSULATION_LE, head, f.tobytes()))


def _read_string(buf: bytes, offset: int, name: str) -> tuple[bytes, int]:
    """(bytes without the NUL, payload offset after it) of the CDR string at ``offset``."""
    if len(buf) < 4 + offset + 4:
        raise CdrLayoutError(f"{name} cut off")
    (length,) = struct.unpack_from("<I", buf, 4 + offset)
    end = 4 + offset + 4 + length
    if not 1 <= length <= 256 or len(buf) < end or buf[end - 1] != 0:
        raise CdrLayoutError(f"{name} of {length} bytes or not NUL-terminated")
    return buf[4 + offset + 4:end - 1], end - 4


def _odometry_floats(buf: bytes) -> tuple[float, np.ndarray]:
    """(stamp s, the ``_ODOM_FLOATS`` float64) of a serialized nav_msgs/Odometry."""
    stamp, _ = _read_header(buf)
    _, offset = _read_string(buf, 8, "frame_id")
    _, offset = _read_string(buf, _align(offset, 4), "child_frame_id")
    start = 4 + _align(offset, 8)
    end = start + 8 * _ODOM_FLOATS
    if not end <= len(buf) < end + 4:
        raise CdrLayoutError(f"Odometry of {len(buf)} bytes (expected {end})")
    return stamp, np.frombuffer(buf, "<f8", _ODOM_FLOATS, start).copy()


def encode_ground_truth(data: GroundTruthData, frame_id: str = WORLD_FRAME) -> bytes:
    """GroundTruthData -> serialized nav_msgs/Odometry, as ``conversions.ground_truth_to_odometry``:
    pose in ``frame_id``; twist in the body frame (child frame ``base_link_gt``): the world
    linear velocity rotated into it, covariances zero."""
    rot = quaternion_to_rotation_matrix(data.quaternion)
    return encode_odometry(data.stamp, data.position, data.quaternion,
                           rot.T @ np.asarray(data.linear_velocity_world), data.angular_velocity_body,
                           frame_id=frame_id, child_frame_id=GROUND_TRUTH_BASE_FRAME)


def decode_ground_truth(buf: bytes, tick: int = 0) -> GroundTruthData:
    """Serialized nav_msgs/Odometry (as ``encode_ground_truth`` writes it) -> GroundTruthData,
    as ``conversions.odometry_to_ground_truth``: the body-frame linear velocity rotated back
    into the world frame."""
    stamp, f = _odometry_floats(buf)
    quat = f[_ODOM_QUAT_XYZW][_WXYZ_FROM_XYZW]
    rot = quaternion_to_rotation_matrix(quat)
    return GroundTruthData(tick=tick, stamp=stamp, position=f[_ODOM_POS].copy(), quaternion=quat,
                           linear_velocity_world=rot @ f[_ODOM_LIN], angular_velocity_body=f[_ODOM_ANG].copy())


def encode_estimate_odometry(data: EstimatedStateData) -> bytes:
    """The estimate as serialized nav_msgs/Odometry, as ``conversions.estimated_state_to_odometry``:
    pose in odom with the position variances on the covariance diagonal, twist in the body frame."""
    cov = np.zeros((6, 6))
    cov[:3, :3] = np.diag(np.asarray(data.covariance_diagonal)[:3])
    return encode_odometry(data.stamp, data.position, data.quaternion, data.linear_velocity_body,
                           data.angular_velocity_body, pose_covariance=cov.reshape(36))


# ----------------------------------------------------------------------------- partial reads


def read_stamp(buf: bytes) -> float:
    """``header.stamp`` (s) of any serialized message that starts with a std_msgs/Header."""
    return _read_header(buf)[0]


def read_mpc_output_status(buf: bytes) -> tuple[int, float, int, int, bool]:
    """(tick, solve_time_ms, iterations, status, command_clamped) of a serialized
    go2_msgs/MpcOutput, without decoding the rest.

    After the header everything in MpcOutput has a fixed size (``_MPC_OUTPUT_BODY_BYTES``,
    tick to command_clamped); the offsets come from the layout, not from the buffer
    length, since the middleware may pad a sample to a multiple of 4 bytes.
    """
    _, start = _body_start(buf, _MPC_OUTPUT_BODY_BYTES, "MpcOutput")
    (tick,) = struct.unpack_from("<Q", buf, start)
    (solve_ms,) = struct.unpack_from("<d", buf, start + 8 + 8 * _MPC_SOLVE)
    iterations, status, clamped = _MPC_TAIL.unpack_from(buf, start + 8 + 8 * _MPC_FLOATS)
    return int(tick), solve_ms, int(iterations), int(status), bool(clamped)


def read_lowstate_tick(buf: bytes) -> int:
    """``tick`` of a serialized go2_msgs/LowState, after the same header and length checks
    as ``decode_lowstate`` (so bytes that pass here decode there): for a reader that uses
    one LowState in ten and need not decode the others."""
    _, start = _body_start(buf, _LOWSTATE_BODY_BYTES, "LowState")
    return int(struct.unpack_from("<Q", buf, start)[0])


def read_mpc_output_tick(buf: bytes) -> int:
    """``tick`` of a serialized go2_msgs/MpcOutput, after the same header and length checks
    as ``decode_mpc_output`` (so bytes that pass here decode there)."""
    _, start = _body_start(buf, _MPC_OUTPUT_BODY_BYTES, "MpcOutput")
    return int(struct.unpack_from("<Q", buf, start)[0])
