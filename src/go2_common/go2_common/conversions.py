"""ROS message objects <-> the project's records: the reference codec (test oracle).

The nodes' hot messages travel as bytes through ``go2_common.fast_cdr``, whose layouts
are read from the generated message classes.  The functions here build and read rclpy
message *objects* field by field, the slow and obvious way: the tests hold every fast
encoder and decoder against them (and against rclpy's own serializer).  Production uses
the small helpers alone: ``twist_to_command`` (/cmd_vel), ``seconds_to_time``,
``estimate_to_tf`` and ``lowstate_to_joint_states`` (/tf, /joint_states at 50 Hz).  Importing
this module needs the ROS environment (rclpy messages).

Quaternion conventions at this boundary: ``LowState.imu_state.quaternion`` is
w, x, y, z (Unitree); ``geometry_msgs/Quaternion`` has x, y, z, w *fields*;
records always hold w, x, y, z.
"""

from __future__ import annotations

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, Quaternion, TransformStamped, Twist, Vector3
from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState

from go2_common import constants as C
from go2_common.rotations import (quaternion_to_rotation_matrix, quaternion_to_rpy,
                                  rpy_to_quaternion)
from go2_common.types import (EstimatedStateData, GroundTruthData, LowStateData,
                              MotorCommand, MpcOutputData, PolicyActionData)
from go2_msgs.msg import (EstimatedState, LowCmd, LowState, MotorCmd, MpcOutput,
                          MotorState, PolicyAction)

from go2_common.names import BASE_FRAME, GROUND_TRUTH_BASE_FRAME, ODOM_FRAME, WORLD_FRAME


# ----------------------------------------------------------------------------- time


def seconds_to_time(seconds: float) -> Time:
    """Seconds (>= 0) -> builtin_interfaces/Time, rounded to the nanosecond."""
    nanoseconds = int(round(seconds * 1e9))
    return Time(sec=nanoseconds // 1_000_000_000, nanosec=nanoseconds % 1_000_000_000)


def time_to_seconds(stamp: Time) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def _set_header(msg, stamp: float, frame_id: str) -> None:
    msg.header.stamp = seconds_to_time(stamp)
    msg.header.frame_id = frame_id


# ----------------------------------------------------------------------------- geometry


def quaternion_wxyz_to_msg(q_wxyz) -> Quaternion:
    w, x, y, z = (float(v) for v in q_wxyz)
    return Quaternion(x=x, y=y, z=z, w=w)


def quaternion_msg_to_wxyz(q: Quaternion) -> np.ndarray:
    return np.array([q.w, q.x, q.y, q.z])


def pose_to_msg(position, quaternion_wxyz) -> Pose:
    """Position (3,) m and quaternion w, x, y, z -> geometry_msgs/Pose."""
    msg = Pose()
    msg.position.x, msg.position.y, msg.position.z = (float(position[0]), float(position[1]),
                                                      float(position[2]))
    msg.orientation = quaternion_wxyz_to_msg(quaternion_wxyz)
    return msg


def vector3_to_msg(v) -> Vector3:
    return Vector3(x=float(v[0]), y=float(v[1]), z=float(v[2]))


def vector3_msg_to_array(v: Vector3) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


def twist_to_command(msg: Twist) -> np.ndarray | None:
    """/cmd_vel -> (vx, vy, wz) body-frame command, or None if it holds NaN/inf."""
    command = np.array([msg.linear.x, msg.linear.y, msg.angular.z], dtype=float)
    return command if np.all(np.isfinite(command)) else None


# ----------------------------------------------------------------------------- LowState


def lowstate_to_msg(data: LowStateData, msg: LowState | None = None) -> LowState:
    """LowStateData -> go2_msgs/LowState (float32 fields, as the Go2 SDK)."""
    msg = msg if msg is not None else LowState()
    _set_header(msg, data.stamp, BASE_FRAME)
    msg.tick = int(data.tick)
    q, dq = np.asarray(data.q, float), np.asarray(data.dq, float)
    ddq = np.zeros(C.NUM_JOINTS) if data.ddq is None else np.asarray(data.ddq, float)
    tau = np.zeros(C.NUM_JOINTS) if data.tau_est is None else np.asarray(data.tau_est, float)
    modes = (np.ones(C.NUM_JOINTS, int) if data.motor_mode is None
             else np.asarray(data.motor_mode, int))
    motors = []
    for i in range(C.NUM_JOINTS):
        motors.append(MotorState(mode=int(modes[i]), q=float(q[i]), dq=float(dq[i]),
                                 ddq=float(ddq[i]), tau_est=float(tau[i])))
    msg.motor_state = motors
    imu = msg.imu_state
    imu.quaternion = np.asarray(data.quaternion, dtype=np.float32)
    imu.gyroscope = np.asarray(data.gyroscope, dtype=np.float32)
    imu.accelerometer = np.asarray(data.accelerometer, dtype=np.float32)
    imu.rpy = np.asarray(np.zeros(3) if data.rpy is None else data.rpy, dtype=np.float32)
    msg.foot_force = np.asarray(np.zeros(4) if data.foot_force is None else data.foot_force,
                                dtype=np.float32)
    return msg


def lowstate_from_msg(msg: LowState) -> LowStateData:
    """go2_msgs/LowState -> LowStateData (float64 arrays)."""
    motors = msg.motor_state
    return LowStateData(
        tick=int(msg.tick),
        stamp=time_to_seconds(msg.header.stamp),
        q=np.array([m.q for m in motors], dtype=float),
        dq=np.array([m.dq for m in motors], dtype=float),
        ddq=np.array([m.ddq for m in motors], dtype=float),
        tau_est=np.array([m.tau_est for m in motors], dtype=float),
        motor_mode=np.array([m.mode for m in motors], dtype=int),
        quaternion=np.array(msg.imu_state.quaternion, dtype=float),
        gyroscope=np.array(msg.imu_state.gyroscope, dtype=float),
        accelerometer=np.array(msg.imu_state.accelerometer, dtype=float),
        rpy=np.array(msg.imu_state.rpy, dtype=float),
        foot_force=np.array(msg.foot_force, dtype=float),
    )


# ----------------------------------------------------------------------------- LowCmd


def motor_command_to_lowcmd(cmd: MotorCommand, msg: LowCmd | None = None) -> LowCmd:
    """MotorCommand -> go2_msgs/LowCmd.  Values are passed as they are (the bridge validates)."""
    msg = msg if msg is not None else LowCmd()
    _set_header(msg, cmd.stamp, BASE_FRAME)
    msg.tick = int(cmd.tick)
    q, dq, kp, kd, tau = (np.asarray(getattr(cmd, f), float) for f in ("q", "dq", "kp", "kd", "tau"))
    modes = np.asarray(cmd.mode, int)
    msg.motor_cmd = [MotorCmd(mode=int(modes[i]), q=float(q[i]), dq=float(dq[i]),
                              kp=float(kp[i]), kd=float(kd[i]), tau=float(tau[i]))
                     for i in range(C.NUM_JOINTS)]
    return msg


def lowcmd_to_motor_command(msg: LowCmd) -> MotorCommand:
    """go2_msgs/LowCmd -> MotorCommand (float64 arrays; not validated here)."""
    motors = msg.motor_cmd
    return MotorCommand(
        q=np.array([m.q for m in motors], dtype=float),
        dq=np.array([m.dq for m in motors], dtype=float),
        kp=np.array([m.kp for m in motors], dtype=float),
        kd=np.array([m.kd for m in motors], dtype=float),
        tau=np.array([m.tau for m in motors], dtype=float),
        mode=np.array([m.mode for m in motors], dtype=int),
        tick=int(msg.tick),
        stamp=time_to_seconds(msg.header.stamp),
    )


# ----------------------------------------------------------------------------- MpcOutput


def mpc_output_to_msg(data: MpcOutputData, msg: MpcOutput | None = None) -> MpcOutput:
    msg = msg if msg is not None else MpcOutput()
    _set_header(msg, data.stamp, ODOM_FRAME)
    msg.tick = int(data.tick)
    zeros12 = np.zeros(12)
    msg.grf = np.asarray(zeros12 if data.grf is None else data.grf, float).reshape(12)
    msg.tau_ff = np.asarray(data.tau_ff, float).reshape(12)
    msg.q_ref = np.asarray(data.q_ref, float).reshape(12)
    msg.dq_ref = np.asarray(zeros12 if data.dq_ref is None else data.dq_ref, float).reshape(12)
    msg.contact = np.asarray(np.zeros(4) if data.contact is None else data.contact, float).reshape(4)
    msg.phase_time_left = np.asarray(
        np.zeros(4) if data.phase_time_left is None else data.phase_time_left, float).reshape(4)
    msg.foot_position_ref = np.asarray(
        zeros12 if data.foot_position_ref is None else data.foot_position_ref, float).reshape(12)
    position = np.zeros(3) if data.base_position_ref is None else data.base_position_ref
    rpy = np.zeros(3) if data.base_rpy_ref is None else data.base_rpy_ref
    msg.base_pose_ref = pose_to_msg(position, rpy_to_quaternion(rpy))
    lin = np.zeros(3) if data.base_linear_velocity_ref is None else data.base_linear_velocity_ref
    ang = np.zeros(3) if data.base_angular_velocity_ref is None else data.base_angular_velocity_ref
    msg.base_twist_ref = Twist(linear=vector3_to_msg(lin), angular=vector3_to_msg(ang))
    msg.command = np.asarray(np.zeros(3) if data.command is None else data.command, float).reshape(3)
    msg.solve_time_ms = float(data.solve_time_ms)
    msg.iterations = int(data.iterations)
    msg.status = int(data.status)
    msg.command_clamped = bool(data.command_clamped)
    return msg


def mpc_output_from_msg(msg: MpcOutput) -> MpcOutputData:
    p = msg.base_pose_ref.position
    return MpcOutputData(
        tick=int(msg.tick),
        stamp=time_to_seconds(msg.header.stamp),
        tau_ff=np.array(msg.tau_ff, dtype=float),
        q_ref=np.array(msg.q_ref, dtype=float),
        dq_ref=np.array(msg.dq_ref, dtype=float),
        grf=np.array(msg.grf, dtype=float).reshape(4, 3),
        contact=np.array(msg.contact, dtype=float),
        phase_time_left=np.array(msg.phase_time_left, dtype=float),
        foot_position_ref=np.array(msg.foot_position_ref, dtype=float).reshape(4, 3),
        base_position_ref=np.array([p.x, p.y, p.z]),
        base_rpy_ref=quaternion_to_rpy(quaternion_msg_to_wxyz(msg.base_pose_ref.orientation)),
        base_linear_velocity_ref=vector3_msg_to_array(msg.base_twist_ref.linear),
        base_angular_velocity_ref=vector3_msg_to_array(msg.base_twist_ref.angular),
        command=np.array(msg.command, dtype=float),
        solve_time_ms=float(msg.solve_time_ms),
        iterations=int(msg.iterations),
        status=int(msg.status),
        command_clamped=bool(msg.command_clamped),
    )


# ----------------------------------------------------------------------------- PolicyAction


def policy_action_to_msg(data: PolicyActionData, msg: PolicyAction | None = None) -> PolicyAction:
    msg = msg if msg is not None else PolicyAction()
    _set_header(msg, data.stamp, BASE_FRAME)
    msg.tick = int(data.tick)
    msg.action = np.asarray(data.action, float).reshape(12)
    msg.inference_time_ms = float(data.inference_time_ms)
    return msg


def policy_action_from_msg(msg: PolicyAction) -> PolicyActionData:
    return PolicyActionData(tick=int(msg.tick), stamp=time_to_seconds(msg.header.stamp),
                            action=np.array(msg.action, dtype=float),
                            inference_time_ms=float(msg.inference_time_ms))


# ----------------------------------------------------------------------------- estimate


def estimated_state_to_msg(data: EstimatedStateData,
                           msg: EstimatedState | None = None) -> EstimatedState:
    msg = msg if msg is not None else EstimatedState()
    _set_header(msg, data.stamp, ODOM_FRAME)
    msg.tick = int(data.tick)
    msg.pose = pose_to_msg(data.position, data.quaternion)
    msg.rpy = np.asarray(data.rpy, float)
    msg.linear_velocity_world = vector3_to_msg(data.linear_velocity_world)
    msg.linear_velocity_body = vector3_to_msg(data.linear_velocity_body)
    msg.angular_velocity_body = vector3_to_msg(data.angular_velocity_body)
    msg.angular_velocity_world = vector3_to_msg(data.angular_velocity_world)
    msg.foot_positions = np.asarray(data.foot_positions_world, float).reshape(12)
    msg.contact_probability = np.asarray(data.contact_probability, float).reshape(4)
    msg.covariance_diagonal = np.asarray(data.covariance_diagonal, float).reshape(18)
    msg.joint_positions = np.asarray(data.joint_positions, float).reshape(12)
    msg.locomotion_since = float(data.locomotion_since)
    return msg


def estimated_state_from_msg(msg: EstimatedState) -> EstimatedStateData:
    p = msg.pose.position
    return EstimatedStateData(
        tick=int(msg.tick),
        stamp=time_to_seconds(msg.header.stamp),
        position=np.array([p.x, p.y, p.z]),
        quaternion=quaternion_msg_to_wxyz(msg.pose.orientation),
        rpy=np.array(msg.rpy, dtype=float),
        linear_velocity_world=vector3_msg_to_array(msg.linear_velocity_world),
        linear_velocity_body=vector3_msg_to_array(msg.linear_velocity_body),
        angular_velocity_body=vector3_msg_to_array(msg.angular_velocity_body),
        angular_velocity_world=vector3_msg_to_array(msg.angular_velocity_world),
        foot_positions_world=np.array(msg.foot_positions, dtype=float).reshape(4, 3),
        contact_probability=np.array(msg.contact_probability, dtype=float),
        covariance_diagonal=np.array(msg.covariance_diagonal, dtype=float),
        joint_positions=np.array(msg.joint_positions, dtype=float),
        locomotion_since=float(msg.locomotion_since),
    )


def estimated_state_to_odometry(data: EstimatedStateData) -> Odometry:
    """The estimate as nav_msgs/Odometry: pose in odom, twist in the body frame (REP-105)."""
    msg = Odometry()
    _set_header(msg, data.stamp, ODOM_FRAME)
    msg.child_frame_id = BASE_FRAME
    msg.pose.pose = pose_to_msg(data.position, data.quaternion)
    cov = np.zeros((6, 6))
    cov[:3, :3] = np.diag(np.asarray(data.covariance_diagonal)[:3])
    msg.pose.covariance = cov.reshape(36)
    msg.twist.twist.linear = vector3_to_msg(data.linear_velocity_body)
    msg.twist.twist.angular = vector3_to_msg(data.angular_velocity_body)
    return msg


# ----------------------------------------------------------------------------- ground truth


def ground_truth_to_odometry(data: GroundTruthData) -> Odometry:
    """Ground truth as nav_msgs/Odometry: pose in ``world``; twist linear in the BODY frame
    (child frame ``base_link_gt``), angular in the body frame."""
    msg = Odometry()
    _set_header(msg, data.stamp, WORLD_FRAME)
    msg.child_frame_id = GROUND_TRUTH_BASE_FRAME
    msg.pose.pose = pose_to_msg(data.position, data.quaternion)
    rot = quaternion_to_rotation_matrix(data.quaternion)
    msg.twist.twist.linear = vector3_to_msg(rot.T @ np.asarray(data.linear_velocity_world))
    msg.twist.twist.angular = vector3_to_msg(data.angular_velocity_body)
    return msg


def odometry_to_ground_truth(msg: Odometry, tick: int = 0) -> GroundTruthData:
    """nav_msgs/Odometry (as written by ground_truth_to_odometry) -> GroundTruthData."""
    p = msg.pose.pose.position
    quat = quaternion_msg_to_wxyz(msg.pose.pose.orientation)
    rot = quaternion_to_rotation_matrix(quat)
    return GroundTruthData(
        tick=tick, stamp=time_to_seconds(msg.header.stamp), position=np.array([p.x, p.y, p.z]),
        quaternion=quat, linear_velocity_world=rot @ vector3_msg_to_array(msg.twist.twist.linear),
        angular_velocity_body=vector3_msg_to_array(msg.twist.twist.angular))


# ----------------------------------------------------------------------------- tf and joints


def transform_stamped(stamp: float, parent: str, child: str, position, quaternion_wxyz) -> TransformStamped:
    """geometry_msgs/TransformStamped of ``child`` in ``parent`` (position m, quaternion w, x, y, z)."""
    msg = TransformStamped()
    _set_header(msg, stamp, parent)
    msg.child_frame_id = child
    msg.transform.translation = vector3_to_msg(position)
    w, x, y, z = (float(v) for v in quaternion_wxyz)
    msg.transform.rotation = Quaternion(x=x, y=y, z=z, w=w)
    return msg


def estimate_to_tf(data: EstimatedStateData) -> TransformStamped:
    """The estimated base pose as the REP 105 transform ``odom`` -> ``base_link``."""
    return transform_stamped(data.stamp, ODOM_FRAME, BASE_FRAME, data.position, data.quaternion)


def lowstate_to_joint_states(data: LowStateData) -> JointState:
    """sensor_msgs/JointState of the 12 joints (``constants.JOINT_NAMES``, motor order): measured
    position, velocity and, where the LowState has it, the estimated torque as effort."""
    msg = JointState()
    _set_header(msg, data.stamp, "")
    msg.name = list(C.JOINT_NAMES)
    msg.position = [float(v) for v in data.q]
    msg.velocity = [float(v) for v in data.dq]
    if data.tau_est is not None:
        msg.effort = [float(v) for v in data.tau_est]
    return msg
