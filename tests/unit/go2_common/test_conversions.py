"""Records -> ROS messages -> records are lossless (up to the float32 fields of LowState/LowCmd)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the ROS environment (run via scripts/test.py)")

from go2_common import conversions as cv  # noqa: E402
from go2_common.rotations import rpy_to_quaternion  # noqa: E402
from go2_common.types import (EstimatedStateData, GroundTruthData, LowStateData,  # noqa: E402
                              MotorCommand, MpcOutputData, PolicyActionData)

RNG = np.random.default_rng(7)


def _assert_records_close(a, b, rtol=0.0, atol=0.0):
    for f in dataclasses.fields(a):
        va, vb = getattr(a, f.name), getattr(b, f.name)
        if va is None:
            continue
        np.testing.assert_allclose(np.asarray(va, float), np.asarray(vb, float), rtol=rtol,
                                   atol=atol, err_msg=f.name)


def test_time_conversion_is_exact_to_the_nanosecond():
    t = cv.seconds_to_time(12.345678901)
    assert (t.sec, t.nanosec) == (12, 345678901)
    assert cv.time_to_seconds(cv.seconds_to_time(0.002 * 7919)) == pytest.approx(15.838, abs=1e-12)


def test_lowstate_roundtrip_float32():
    quat = rpy_to_quaternion([0.1, -0.2, 0.3])
    data = LowStateData(tick=123, stamp=0.246, q=RNG.normal(size=12), dq=RNG.normal(size=12),
                        quaternion=quat, gyroscope=RNG.normal(size=3),
                        accelerometer=[0.1, 0.2, 9.81], foot_force=[10, 20, 30, 40],
                        tau_est=RNG.normal(size=12), ddq=RNG.normal(size=12),
                        rpy=[0.1, -0.2, 0.3], motor_mode=np.ones(12, int))
    back = cv.lowstate_from_msg(cv.lowstate_to_msg(data))
    assert back.tick == 123 and back.stamp == pytest.approx(0.246, abs=1e-9)
    _assert_records_close(data, back, rtol=1e-6, atol=1e-6)  # float32 on the wire


def test_lowcmd_roundtrip():
    cmd = MotorCommand.hold(RNG.normal(size=12), kp=28.0, kd=1.0, tau=RNG.normal(size=12),
                            tick=5, stamp=0.01)
    back = cv.lowcmd_to_motor_command(cv.motor_command_to_lowcmd(cmd))
    assert back.tick == 5
    _assert_records_close(cmd, back, rtol=1e-6, atol=1e-6)


def test_mpc_output_roundtrip_exact():
    data = MpcOutputData(tick=9, stamp=0.018, tau_ff=RNG.normal(size=12), q_ref=RNG.normal(size=12),
                         dq_ref=RNG.normal(size=12), grf=RNG.normal(size=(4, 3)),
                         contact=[1, 0, 0, 1], phase_time_left=[0.1, 0.05, 0.05, 0.1],
                         foot_position_ref=RNG.normal(size=(4, 3)), base_position_ref=[1, 2, 0.3],
                         base_rpy_ref=[0.01, -0.02, 1.0], base_linear_velocity_ref=[0.5, 0, 0],
                         base_angular_velocity_ref=[0, 0, 0.2], solve_time_ms=0.4,
                         iterations=25, status=1, command_clamped=True)
    back = cv.mpc_output_from_msg(cv.mpc_output_to_msg(data))
    assert (back.tick, back.status, back.iterations, back.command_clamped) == (9, 1, 25, True)
    _assert_records_close(data, back, atol=1e-12)


def test_policy_action_and_estimate_roundtrip():
    act = PolicyActionData(tick=10, stamp=0.02, action=RNG.normal(size=12), inference_time_ms=0.3)
    _assert_records_close(act, cv.policy_action_from_msg(cv.policy_action_to_msg(act)))
    est = EstimatedStateData(tick=3, stamp=0.006, position=np.array([1.0, -2.0, 0.3]),
                             quaternion=rpy_to_quaternion([0.0, 0.1, 0.5]),
                             rpy=np.array([0.0, 0.1, 0.5]), linear_velocity_world=RNG.normal(size=3),
                             linear_velocity_body=RNG.normal(size=3),
                             angular_velocity_body=RNG.normal(size=3),
                             angular_velocity_world=RNG.normal(size=3),
                             foot_positions_world=RNG.normal(size=(4, 3)),
                             contact_probability=np.array([1, 0, 0.5, 1.0]),
                             covariance_diagonal=RNG.uniform(size=18),
                             joint_positions=RNG.normal(size=12))
    _assert_records_close(est, cv.estimated_state_from_msg(cv.estimated_state_to_msg(est)), atol=1e-12)


def test_ground_truth_odometry_twist_is_in_the_body_frame():
    # Yawed by 90 degrees, moving along world +x: the body sees the motion along body -y.
    gt = GroundTruthData(tick=1, stamp=0.002, position=np.array([0.0, 0.0, 0.3]),
                         quaternion=rpy_to_quaternion([0.0, 0.0, np.pi / 2]),
                         linear_velocity_world=np.array([1.0, 0.0, 0.0]),
                         angular_velocity_body=np.array([0.0, 0.0, 0.5]))
    odom = cv.ground_truth_to_odometry(gt)
    assert odom.header.frame_id == "world" and odom.child_frame_id == "base_link_gt"  # not the estimate's
    np.testing.assert_allclose([odom.twist.twist.linear.x, odom.twist.twist.linear.y], [0.0, -1.0],
                               atol=1e-12)
    back = cv.odometry_to_ground_truth(odom, tick=1)
    _assert_records_close(gt, back, atol=1e-12)


def test_twist_to_command_rejects_non_finite():
    from geometry_msgs.msg import Twist

    msg = Twist()
    msg.linear.x, msg.linear.y, msg.angular.z = 0.5, -0.1, 0.3
    np.testing.assert_array_equal(cv.twist_to_command(msg), [0.5, -0.1, 0.3])
    msg.angular.z = float("nan")
    assert cv.twist_to_command(msg) is None
