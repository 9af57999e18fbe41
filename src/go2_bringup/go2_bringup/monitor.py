"""The bringup's own node: publishes /cmd_vel and records what the summary needs.

It reads ground truth only for evaluation (the controllers never do).  The
monitor must not compete with the stack for the two cores, so every 500 Hz
topic is a raw tick subscription (``go2_common.tick_node``): /lowcmd and
/policy/action are only counted, the MPC's solve time and status are read from
the end of the raw message, and ground truth and estimates (``fast_cdr``) are
fully decoded only every ``SAMPLE_EVERY_TICKS`` ticks (100 Hz; RMSEs over 100 Hz samples).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from go2_common import conversions as cv
from go2_common.constants import CONTROL_DT
from go2_common.fast_cdr import (decode_estimated_state, decode_ground_truth, read_mpc_output_status,
                                 read_stamp)
from go2_common.heading import LOCOMOTION_STATE, parse_controller_status, status_reason
from go2_common.ros_support import COMMAND_QOS, LATCHED_QOS, STATUS_LOG_QOS, STREAM_QOS
from go2_common.rotations import quaternion_to_rotation_matrix
from go2_common.scenario import Scenario
from go2_common.tick_node import TickNode
from go2_common.types import MPC_STATUS_FALLBACK_PREVIOUS, MPC_STATUS_FALLBACK_STATIC
from go2_msgs.msg import EstimatedState, LowCmd, MpcOutput, PolicyAction
from go2_bringup.summary import RunRecord

#: Ground truth and estimates are decoded every this many ticks (2 ms each).
SAMPLE_EVERY_TICKS = 5


def _sampled(raw: bytes) -> float | None:
    """The stamp of a message on a sampled tick, else None (not worth decoding)."""
    stamp = read_stamp(raw)
    return stamp if round(stamp / CONTROL_DT) % SAMPLE_EVERY_TICKS == 0 else None


def ground_height(scenario: Scenario, x: float) -> float:
    """Approximate ground height under the base, m (slope rises towards +x; uneven is centred on 0)."""
    if scenario.terrain == "slope":
        return x * math.tan(math.radians(scenario.slope_deg))
    return 0.0


class RunMonitor(TickNode):
    def __init__(self, command: tuple[float, float, float], scenario: Scenario, **kwargs) -> None:
        super().__init__("bringup_monitor", **kwargs)
        self.record = RunRecord()
        self.scenario = scenario
        self.bridge_stats: dict = {}
        self.estimator_stats: dict = {}
        self.last_sim_time = 0.0
        self._command = tuple(float(c) for c in command)
        self._cmd_pub = self.create_publisher(Twist, "/cmd_vel", LATCHED_QOS)
        self.publish_command(command)
        # Commands from elsewhere (``ros2 topic pub /cmd_vel``): the RMSEs are taken against
        # the command in force, not the one the run started with.
        self.create_subscription(Twist, "/cmd_vel", self._on_cmd_vel, COMMAND_QOS)
        self.create_tick_subscription(Odometry, "/sim/ground_truth", self._on_truth, STREAM_QOS,
                                      raw=True)
        # The rates are counted from these, so a monitor that falls behind on a busy
        # machine must catch up rather than lose messages: a deep queue (2 s at 500 Hz).
        # Passive (tick_node): drained whenever ground truth (100 Hz) wakes the monitor,
        # instead of ~1500 wake-ups a second.
        counted = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                             history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
        for msg_type, topic, handler in ((MpcOutput, "/ccmpc/output", self._on_mpc),
                                         (LowCmd, "/lowcmd", self._on_lowcmd),
                                         (PolicyAction, "/policy/action", self._on_policy),
                                         (EstimatedState, "/state_estimate", self._on_estimate)):
            self.create_tick_subscription(msg_type, topic, handler, counted, raw=True, wakes=False)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)
        # Every transition, not just the newest: the estimator publishes them latched (depth
        # 1), and a reader of depth 1 keeps only the last of those it has not taken yet.  In
        # an overloaded realtime run this monitor (a normal process below the SCHED_FIFO
        # stack) took HOLD -> LOCOMOTION and LOCOMOTION -> DAMPING 0.35 s apart together, kept
        # the second, and reported neither the locomotion start nor the stop.
        self.create_subscription(String, "/controller/status", self._on_status, STATUS_LOG_QOS)

    def publish_command(self, command: tuple[float, float, float]) -> None:
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = (float(c) for c in command)
        self._cmd_pub.publish(msg)

    # ------------------------------------------------------------------ callbacks

    def _on_cmd_vel(self, msg: Twist) -> None:
        command = cv.twist_to_command(msg)
        if command is None:  # NaN/inf: the controllers ignore it too
            return
        command = tuple(float(c) for c in command)
        if command != self._command:  # (this node's own latched command comes back here)
            self._command = command
            self.record.command_changes.append((self.last_sim_time, command))
            self.get_logger().info(f"t={self.last_sim_time:.2f} s: /cmd_vel changed to {list(command)}")

    def _on_truth(self, raw: bytes) -> None:
        try:
            if _sampled(raw) is None:
                return
            truth = decode_ground_truth(raw)
        except ValueError as exc:  # fast_cdr.CdrLayoutError: not the bridge's Odometry
            self.get_logger().warn(f"undecodable /sim/ground_truth ignored: {exc}",
                                   throttle_duration_sec=1.0)
            return
        rec = self.record
        if rec.truth_t and truth.stamp <= rec.truth_t[-1]:
            return  # the bridge republishes tick 0 until the controller answers
        rot = quaternion_to_rotation_matrix(truth.quaternion)
        rec.truth_t.append(truth.stamp)
        rec.truth_height.append(truth.position[2] - ground_height(self.scenario, truth.position[0]))
        rec.truth_tilt.append(math.acos(max(-1.0, min(1.0, rot[2, 2]))))
        rec.truth_v_body.append(rot.T @ truth.linear_velocity_world)
        rec.truth_w_body.append(truth.angular_velocity_body)
        rec.truth_xy.append((truth.position[0], truth.position[1]))
        rec.truth_yaw.append(math.atan2(rot[1, 0], rot[0, 0]))
        rec.truth_v_world[round(truth.stamp, 6)] = truth.linear_velocity_world
        self.last_sim_time = truth.stamp

    def _seen(self, topic: str, raw: bytes) -> None:
        """Widen ``topic``'s stamp window (see ``summary.observed_rate``)."""
        try:
            stamp = read_stamp(raw)
        except ValueError:  # not a message of this layout: counted, but no stamp
            return
        span = self.record.stamp_span.get(topic)
        if span is None:
            self.record.stamp_span[topic] = [stamp, stamp]
        else:
            span[0], span[1] = min(span[0], stamp), max(span[1], stamp)

    def _on_mpc(self, raw: bytes) -> None:
        _, solve_ms, _, status, _ = read_mpc_output_status(raw)
        self._seen("/ccmpc/output", raw)
        rec = self.record
        rec.mpc_count += 1
        rec.mpc_solve_ms.append(solve_ms)
        if status in (MPC_STATUS_FALLBACK_PREVIOUS, MPC_STATUS_FALLBACK_STATIC):
            rec.mpc_fallbacks += 1

    def _on_lowcmd(self, raw: bytes) -> None:
        self._seen("/lowcmd", raw)
        self.record.lowcmd_count += 1

    def _on_policy(self, raw: bytes) -> None:
        self._seen("/policy/action", raw)
        self.record.policy_count += 1

    def _on_estimate(self, raw: bytes) -> None:
        if _sampled(raw) is None:
            return
        est = decode_estimated_state(raw)
        self.record.estimate_v_world[round(est.stamp, 6)] = est.linear_velocity_world.copy()

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name == "sim_bridge":
                self.bridge_stats = {kv.key: _number(kv.value) for kv in status.values}
            elif status.name == "state_estimator":
                self.estimator_stats = {kv.key: _number(kv.value) for kv in status.values}

    def _on_status(self, msg: String) -> None:
        state, t = parse_status(msg.data, self.last_sim_time)
        reason = status_reason(msg.data)  # the time is in t
        self.record.controller_states.append((round(t, 4), state, reason))
        if state == LOCOMOTION_STATE and self.record.locomotion_start_s is None:
            self.record.locomotion_start_s = t


def parse_status(text: str, fallback_t: float) -> tuple[str, float]:
    """(state, sim time) of a /controller/status text ``"STATE: reason (t=12.345 s)"``
    (``go2_common.heading.parse_controller_status``); a status without that stamp gets
    ``fallback_t`` (the monitor's newest ground-truth time, which trails the transition
    by up to the monitor's lag)."""
    state, t = parse_controller_status(text)
    return state, (fallback_t if t is None else t)


def _number(text: str):
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text else value
