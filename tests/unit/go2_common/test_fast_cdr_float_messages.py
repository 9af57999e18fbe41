"""The numpy CDR codec of MpcOutput, EstimatedState and PolicyAction agrees with rclpy.

As in test_fast_cdr.py: rclpy decodes our bytes to the message ``conversions`` builds from
the same record, and our decode of rclpy's bytes gives what ``conversions`` gives from
rclpy's decode, value for value (bit-identical: these are all float64).  Bytes that are not
such a message raise ``CdrLayoutError`` and nothing else.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from go2_common import conversions as cv  # noqa: E402
from go2_common.fast_cdr import (CdrLayoutError, decode_estimated_state,  # noqa: E402
                                 decode_lowstate, decode_mpc_output, decode_policy_action,
                                 encode_estimated_state, encode_lowcmd, encode_mpc_output,
                                 encode_policy_action, read_mpc_output_status,
                                 read_mpc_output_tick)
from go2_common.rotations import rpy_to_quaternion  # noqa: E402
from go2_common.types import (EstimatedStateData, MotorCommand, MpcOutputData,  # noqa: E402
                              PolicyActionData)
from go2_msgs.msg import EstimatedState, MpcOutput, PolicyAction  # noqa: E402

RNG = np.random.default_rng(11)
FRAME_IDS = ["", "b", "odom", "base_link", "a_much_longer_frame_id_x", "é" * 7]


def _mpc(tick=2**33 + 5, stamp=7.318, **overrides) -> MpcOutputData:
    data = MpcOutputData(
        tick=tick, stamp=stamp, tau_ff=RNG.normal(size=12), q_ref=RNG.normal(size=12),
        dq_ref=RNG.normal(size=12), grf=RNG.normal(size=(4, 3)) * 50,
        contact=RNG.integers(0, 2, 4).astype(float), phase_time_left=RNG.uniform(0, 0.2, 4),
        foot_position_ref=RNG.normal(size=(4, 3)), base_position_ref=RNG.normal(size=3),
        base_rpy_ref=RNG.uniform(-1, 1, 3), base_linear_velocity_ref=RNG.normal(size=3),
        base_angular_velocity_ref=RNG.normal(size=3), command=RNG.normal(size=3),
        solve_time_ms=float(RNG.uniform(0, 5)),
        iterations=int(RNG.integers(0, 2**32)), status=int(RNG.integers(0, 5)),
        command_clamped=bool(RNG.integers(0, 2)))
    return dataclasses.replace(data, **overrides)


def _estimate(tick=424242, stamp=3.002, locomotion_since=2.5) -> EstimatedStateData:
    return EstimatedStateData(
        tick=tick, stamp=stamp, position=RNG.normal(size=3),
        quaternion=rpy_to_quaternion(RNG.normal(size=3)), rpy=RNG.normal(size=3),
        linear_velocity_world=RNG.normal(size=3), linear_velocity_body=RNG.normal(size=3),
        angular_velocity_body=RNG.normal(size=3), angular_velocity_world=RNG.normal(size=3),
        foot_positions_world=RNG.normal(size=(4, 3)), contact_probability=RNG.uniform(0, 1, 4),
        covariance_diagonal=RNG.uniform(0, 1e-2, 18), joint_positions=RNG.normal(size=12),
        locomotion_since=locomotion_since)


def test_not_in_locomotion_travels_as_nan():
    """NaN (not in LOCOMOTION) survives both encoders, and rclpy reads it as NaN."""
    data = _estimate(locomotion_since=math.nan)
    for raw in (encode_estimated_state(data), serialize_message(cv.estimated_state_to_msg(data))):
        assert math.isnan(decode_estimated_state(raw).locomotion_since)
        assert math.isnan(deserialize_message(raw, EstimatedState).locomotion_since)
    assert math.isnan(EstimatedStateData(**{f: getattr(data, f) for f in (
        "tick", "stamp", "position", "quaternion", "rpy", "linear_velocity_world", "linear_velocity_body",
        "angular_velocity_body", "angular_velocity_world", "foot_positions_world", "contact_probability",
        "covariance_diagonal", "joint_positions")}).locomotion_since)  # the default


def _policy(tick=1230, stamp=2.46) -> PolicyActionData:
    return PolicyActionData(tick=tick, stamp=stamp, action=RNG.normal(size=12),
                            inference_time_ms=float(RNG.uniform(0, 2)))


def _assert_records_equal(fast, slow) -> None:
    """Same fields, same values (NaN equal to NaN), same shapes; ints as ints, bools as bools."""
    assert type(fast) is type(slow)
    for field in dataclasses.fields(slow):
        a, b = getattr(fast, field.name), getattr(slow, field.name)
        if isinstance(b, np.ndarray):
            assert isinstance(a, np.ndarray) and a.dtype == b.dtype, field.name
            np.testing.assert_array_equal(a, b, err_msg=field.name, strict=True)
        else:
            assert type(a) is type(b) and (a == b or (a != a and b != b)), (field.name, a, b)


CASES = {
    "mpc": (_mpc, MpcOutput, encode_mpc_output, decode_mpc_output, cv.mpc_output_to_msg,
            cv.mpc_output_from_msg),
    "estimate": (_estimate, EstimatedState, encode_estimated_state, decode_estimated_state,
                 cv.estimated_state_to_msg, cv.estimated_state_from_msg),
    "policy": (_policy, PolicyAction, encode_policy_action, decode_policy_action,
               cv.policy_action_to_msg, cv.policy_action_from_msg),
}


@pytest.mark.parametrize("kind", CASES)
@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_encoding_decodes_to_the_same_message(kind, frame_id):
    make, msg_type, encode, _, to_msg, _ = CASES[kind]
    data = make()
    msg = to_msg(data)
    msg.header.frame_id = frame_id
    assert deserialize_message(encode(data, frame_id), msg_type) == msg


@pytest.mark.parametrize("kind", CASES)
@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_decode_equals_rclpy(kind, frame_id):
    make, msg_type, _, decode, to_msg, from_msg = CASES[kind]
    msg = to_msg(make())
    msg.header.frame_id = frame_id
    raw = serialize_message(msg)
    _assert_records_equal(decode(raw), from_msg(deserialize_message(raw, msg_type)))


@pytest.mark.parametrize("kind", CASES)
def test_round_trip_is_bit_identical_to_the_rclpy_path(kind):
    """What a subscriber gets: decode(encode(r)) == from_msg(deserialize(serialize(to_msg(r))))."""
    make, msg_type, encode, decode, to_msg, from_msg = CASES[kind]
    for _ in range(20):
        data = make(tick=int(RNG.integers(0, 2**63)), stamp=float(RNG.uniform(0, 1e4)))
        slow = from_msg(deserialize_message(serialize_message(to_msg(data)), msg_type))
        _assert_records_equal(decode(encode(data)), slow)


def test_mpc_output_optional_fields_default_to_zeros_as_in_conversions():
    data = MpcOutputData(tick=3, stamp=0.006, tau_ff=RNG.normal(size=12), q_ref=RNG.normal(size=12))
    raw = encode_mpc_output(data)
    assert deserialize_message(raw, MpcOutput) == cv.mpc_output_to_msg(data)
    slow = cv.mpc_output_from_msg(deserialize_message(serialize_message(cv.mpc_output_to_msg(data)),
                                                      MpcOutput))
    _assert_records_equal(decode_mpc_output(raw), slow)


def test_non_finite_values_pass_through():
    """The codec carries values, the consumers validate them (e.g. the LLC rejects a NaN tau_ff)."""
    nan_mpc = _mpc(tau_ff=np.full(12, np.nan), q_ref=np.r_[np.inf, -np.inf, np.zeros(10)],
                   solve_time_ms=float("nan"))
    slow = cv.mpc_output_from_msg(deserialize_message(serialize_message(cv.mpc_output_to_msg(nan_mpc)),
                                                      MpcOutput))
    _assert_records_equal(decode_mpc_output(encode_mpc_output(nan_mpc)), slow)
    est = _estimate()
    est.linear_velocity_world = np.array([np.nan, 1.0, np.inf])
    fast = decode_estimated_state(encode_estimated_state(est))
    np.testing.assert_array_equal(fast.linear_velocity_world, est.linear_velocity_world)


def test_mpc_output_with_a_quaternion_that_has_no_rpy_decodes_with_nan_rpy():
    """rclpy's path (quaternion_to_rpy) raises on it; the bytes are a well-formed message."""
    msg = cv.mpc_output_to_msg(_mpc())
    msg.base_pose_ref.orientation.w = 0.0
    msg.base_pose_ref.orientation.x = msg.base_pose_ref.orientation.y = 0.0
    msg.base_pose_ref.orientation.z = 0.0
    fast = decode_mpc_output(serialize_message(msg))
    assert np.isnan(fast.base_rpy_ref).all() and fast.base_rpy_ref.shape == (3,)
    np.testing.assert_array_equal(fast.tau_ff, msg.tau_ff)


def test_decoded_arrays_are_writeable_and_do_not_alias_the_buffer():
    raw = encode_mpc_output(_mpc())
    fast = decode_mpc_output(raw)
    before = fast.tau_ff.copy()
    fast.tau_ff += 1.0  # consumers may work in place
    np.testing.assert_array_equal(fast.q_ref, decode_mpc_output(raw).q_ref)  # no overlap
    np.testing.assert_array_equal(decode_mpc_output(raw).tau_ff, before)
    assert fast.grf.shape == (4, 3) and fast.foot_position_ref.shape == (4, 3)


@pytest.mark.parametrize("kind", CASES)
def test_middleware_end_padding_is_accepted_and_no_more(kind):
    """rmw_fastrtps pads a sample to a multiple of 4 bytes (MpcOutput 698 -> 700 seen live)."""
    make, _, encode, decode, _, _ = CASES[kind]
    data = make()
    raw = encode(data)
    for padding in (b"", b"\x00", b"\x00\x00", b"\x00\x00\x00"):
        assert decode(raw + padding).tick == data.tick
    with pytest.raises(CdrLayoutError):
        decode(raw + b"\x00" * 4)


@pytest.mark.parametrize("kind", CASES)
def test_every_truncation_raises_layout_error(kind):
    make, _, encode, decode, _, _ = CASES[kind]
    raw = encode(make(), "base_link")
    for n in range(len(raw)):
        with pytest.raises(CdrLayoutError):
            decode(raw[:n])


@pytest.mark.parametrize("kind", CASES)
def test_malformed_and_foreign_bytes_raise_layout_error(kind):
    make, _, encode, decode, _, _ = CASES[kind]
    raw = encode(make(), "odom")  # frame_id length 5 at bytes 12..16, "odom\0" at 16..21
    bad = [
        b"\x00\x00\x00\x00" + raw[4:],  # big-endian CDR
        b"\x00\x01\x01\x00" + raw[4:],  # options we do not know
        raw[:12] + (0).to_bytes(4, "little") + raw[16:],  # frame_id length 0 (no NUL)
        raw[:12] + (2**32 - 1).to_bytes(4, "little") + raw[16:],  # absurd frame_id length
        raw[:12] + (4).to_bytes(4, "little") + raw[16:],  # "odo" + "m": not NUL-terminated
        raw[:20] + b"x" + raw[21:],  # the NUL overwritten
        encode_lowcmd(MotorCommand()),
    ]
    others = [encode_mpc_output(_mpc()), encode_estimated_state(_estimate()),
              encode_policy_action(_policy())]
    bad += [other for other in others if len(other) != len(raw)]
    for buf in bad:
        with pytest.raises(CdrLayoutError):
            decode(buf)
    with pytest.raises(CdrLayoutError):
        decode_lowstate(raw)


@pytest.mark.parametrize("kind", CASES)
def test_random_bytes_give_a_record_or_layout_error_never_another_exception(kind):
    make, _, encode, decode, _, _ = CASES[kind]
    rng = np.random.default_rng(5)
    size = len(encode(make()))
    for _ in range(300):
        n = int(rng.integers(0, size + 8))
        body = rng.integers(0, 256, n, dtype=np.uint8).tobytes()
        # valid encapsulation and a short frame_id length half of the time
        if rng.random() < 0.5 and n >= 16:
            body = b"\x00\x01\x00\x00" + body[4:12] + int(rng.integers(0, 40)).to_bytes(4, "little") + body[16:]
        try:
            decode(body)
        except CdrLayoutError:
            pass


@pytest.mark.parametrize("frame_id", FRAME_IDS)
def test_mpc_tick_peek_agrees_with_decode(frame_id):
    data = _mpc(status=2, command_clamped=True)
    raw = encode_mpc_output(data, frame_id)
    assert read_mpc_output_tick(raw) == data.tick
    assert read_mpc_output_status(raw) == (data.tick, data.solve_time_ms, data.iterations, 2, True)
    with pytest.raises(CdrLayoutError):
        read_mpc_output_tick(raw[:-1])


def test_encoders_refuse_wrong_shapes_and_out_of_range_integers():
    with pytest.raises(ValueError):
        encode_mpc_output(_mpc(tau_ff=np.zeros(11)))
    with pytest.raises(ValueError):
        encode_mpc_output(_mpc(iterations=2**32))
    with pytest.raises(ValueError):
        encode_mpc_output(_mpc(status=256))
    est = _estimate()
    est.covariance_diagonal = np.zeros(17)
    with pytest.raises(ValueError):
        encode_estimated_state(est)
    with pytest.raises(ValueError):
        encode_policy_action(PolicyActionData(tick=0, stamp=0.0, action=np.zeros(13)))


def test_the_float_runs_are_read_from_the_message_definitions():
    """Layouts from the generated classes, against counts by hand from the .msg files:
    MpcOutput 4 x 12 + 2 x 4 + 12 + Pose 7 + Twist 6 + 3 + 1 = 85 float64, then uint32,
    uint8, bool; EstimatedState 7 + 3 + 4 x 3 + 12 + 4 + 18 + 12 + 1 = 69."""
    from go2_common.fast_cdr import FloatRun
    from go2_msgs.msg import LowState

    mpc = FloatRun(MpcOutput)
    assert mpc.floats == 85 and mpc.body_bytes == 8 + 8 * 85 + 4 + 1 + 1
    assert mpc["grf"] == slice(0, 12) and mpc["command"] == slice(81, 84) and mpc["solve_time_ms"] == slice(84, 85)
    assert mpc.sub("base_pose_ref", 3, 7) == slice(71, 75) and mpc.tail_fields == ("iterations", "status",
                                                                                   "command_clamped")
    est = FloatRun(EstimatedState)
    assert est.floats == 69 and est["locomotion_since"] == slice(68, 69) and est.tail.size == 0
    assert FloatRun(PolicyAction).floats == 13
    with pytest.raises(CdrLayoutError, match="no fixed layout"):
        FloatRun(LowState)  # nested MotorState structs: a dtype of its own, not a float run
    with pytest.raises(IndexError):
        mpc.sub("command", 2, 4)
