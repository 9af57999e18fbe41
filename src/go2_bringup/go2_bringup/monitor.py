"""The bringup's own node: publishes /cmd_vel and records what the summary needs.

It reads ground truth only for evaluation (the controllers never do).  The
monitor must not compete with the stack for the two cores, so it subscribes to
no 500 Hz topic (each would cost its publisher and the monitor a DDS delivery per
tick): ground truth (/sim/ground_truth) and the estimate (/odom) come at 100 Hz,
every ``SAMPLE_EVERY_TICKS`` ticks, as raw tick subscriptions
(``go2_common.tick_node``, decoded with ``fast_cdr``); the rates, the MPC's cycle
times and fallbacks are the nodes' own counts on /diagnostics
(``go2_common.diagnostics``).
"""

from __future__ import annotations

import math

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from go2_common import conversions as cv
from go2_common import names
from go2_common.constants import CONTROL_DT
from go2_common.diagnostics import parse_value
from go2_common.fast_cdr import decode_ground_truth, read_stamp
from go2_common.heading import LOCOMOTION_STATE, parse_controller_status, status_reason
from go2_common.ros_support import COMMAND_QOS, LATCHED_QOS, STATUS_LOG_QOS, STREAM_QOS
from go2_common.rotations import quaternion_to_rotation_matrix
from go2_common.scenario import Scenario
from go2_common.tick_node import TickNode
from go2_bringup.summary import RunRecord

#: Ground truth and estimates are sampled every this many ticks (2 ms each): the bridge's
#: ``ground_truth_every`` and the estimator's ``odom_every_ticks``.
SAMPLE_EVERY_TICKS = 5
#: /diagnostics status name -> (topic whose rate it reports, count keys summed).
OUTPUT_COUNTS = {"ccmpc": (names.MPC_OUTPUT, ("solved", "fallbacks")),
                 "policy": (names.POLICY_ACTION, ("published",)),
                 "state_estimator": (names.LOWCMD, ("ticks",))}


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
    """``pose_source`` ``"ground_truth"``: the simulation's /sim/ground_truth (sim time);
    ``"estimate"``: the estimator's /odom (robot mode: a robot has no ground truth), every
    message, its wall-clock stamps made relative to the first one seen."""

    def __init__(self, command: tuple[float, float, float], scenario: Scenario,
                 pose_source: str = "ground_truth", **kwargs) -> None:
        super().__init__("bringup_monitor", **kwargs)
        if pose_source not in ("ground_truth", "estimate"):
            raise ValueError(f"pose_source must be 'ground_truth' or 'estimate', not {pose_source!r}")
        self.record = RunRecord()
        self.scenario = scenario
        self.pose_source = pose_source
        self._time_origin: float | None = None if pose_source == "estimate" else 0.0
        self.bridge_stats: dict = {}
        self.estimator_stats: dict = {}
        self.last_sim_time = 0.0
        self._command = tuple(float(c) for c in command)
        self._cmd_pub = self.create_publisher(Twist, names.CMD_VEL, LATCHED_QOS)
        self.publish_command(command)
        # Commands from elsewhere (``ros2 topic pub /cmd_vel``): the RMSEs are taken against
        # the command in force, not the one the run started with.
        self.create_subscription(Twist, names.CMD_VEL, self._on_cmd_vel, COMMAND_QOS)
        if pose_source == "ground_truth":
            self.create_tick_subscription(Odometry, names.GROUND_TRUTH, self._on_truth, STREAM_QOS,
                                          raw=True)
            # Passive (tick_node): drained whenever ground truth wakes the monitor; the
            # estimator publishes /odom on the same ticks.
            self.create_tick_subscription(Odometry, names.ODOM, self._on_estimate, STREAM_QOS, raw=True,
                                          wakes=False)
        else:
            self.create_tick_subscription(Odometry, names.ODOM, self._on_truth, STREAM_QOS, raw=True)
        self.create_subscription(DiagnosticArray, names.DIAGNOSTICS, self._on_diagnostics, 10)
        # Every transition, not just the newest: the estimator publishes them latched (depth
        # 1), and a reader of depth 1 keeps only the last of those it has not taken yet.  In
        # an overloaded realtime run this monitor (a normal process below the SCHED_FIFO
        # stack) took HOLD -> LOCOMOTION and LOCOMOTION -> DAMPING 0.35 s apart together, kept
        # the second, and reported neither the locomotion start nor the stop.
        self.create_subscription(String, names.CONTROLLER_STATUS, self._on_status, STATUS_LOG_QOS)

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

    def relative_time(self, stamp: float) -> float:
        """``stamp`` on the record's time axis (robot mode: from the first stamp seen)."""
        if self._time_origin is None:
            self._time_origin = stamp
        return stamp - self._time_origin

    def _on_truth(self, raw: bytes) -> None:
        try:
            if self.pose_source == "ground_truth" and _sampled(raw) is None:
                return
            truth = decode_ground_truth(raw)
        except ValueError as exc:  # fast_cdr.CdrLayoutError: not the bridge's Odometry
            self.get_logger().warn(f"undecodable Odometry ignored: {exc}",
                                   throttle_duration_sec=1.0)
            return
        rec = self.record
        stamp = self.relative_time(truth.stamp)
        if rec.truth_t and stamp <= rec.truth_t[-1]:
            return  # the bridge republishes tick 0 until the controller answers
        rot = quaternion_to_rotation_matrix(truth.quaternion)
        rec.truth_t.append(stamp)
        rec.truth_height.append(truth.position[2] - ground_height(self.scenario, truth.position[0]))
        rec.truth_tilt.append(math.acos(max(-1.0, min(1.0, rot[2, 2]))))
        rec.truth_v_body.append(rot.T @ truth.linear_velocity_world)
        rec.truth_w_body.append(truth.angular_velocity_body)
        rec.truth_xy.append((truth.position[0], truth.position[1]))
        rec.truth_yaw.append(math.atan2(rot[1, 0], rot[0, 0]))
        if self.pose_source == "ground_truth":
            rec.truth_v_world[round(stamp, 6)] = truth.linear_velocity_world
        self.last_sim_time = stamp

    def _on_estimate(self, raw: bytes) -> None:
        try:
            if _sampled(raw) is None:
                return
            est = decode_ground_truth(raw)  # the same Odometry layout: pose, body twist
        except ValueError:  # not the estimator's Odometry
            return
        self.record.estimate_v_world[round(est.stamp, 6)] = est.linear_velocity_world

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: parse_value(kv.value) for kv in status.values}
            if status.name == "sim_bridge":
                self.bridge_stats = values
            elif status.name == "state_estimator":
                self.estimator_stats = values
            if status.name in OUTPUT_COUNTS:
                self._take_counts(status.name, values)

    def _take_counts(self, name: str, values: dict) -> None:
        """The newest counts of a node's outputs (they only grow; diagnostics can be reordered)."""
        topic, keys = OUTPUT_COUNTS[name]
        rec = self.record
        count = sum(int(values.get(k, 0) or 0) for k in keys)
        if count < rec.output_counts.get(topic, 0):
            return
        rec.output_counts[topic] = count
        first, last = values.get("first_stamp"), values.get("last_stamp")
        if isinstance(first, (int, float)) and isinstance(last, (int, float)):
            rec.stamp_span[topic] = [float(first), float(last)]
        if name == "ccmpc":
            rec.mpc_fallbacks = int(values.get("fallbacks", 0) or 0)
            p50, p99 = values.get("cycle_ms_p50"), values.get("cycle_ms_p99")
            rec.mpc_cycle_ms = ((float(p50), float(p99)) if isinstance(p50, (int, float))
                                and isinstance(p99, (int, float)) else None)

    def _on_status(self, msg: String) -> None:
        state, t = parse_status(msg.data, self.last_sim_time, self.relative_time)
        reason = status_reason(msg.data)  # the time is in t
        self.record.controller_states.append((round(t, 4), state, reason))
        if state == LOCOMOTION_STATE and self.record.locomotion_start_s is None:
            self.record.locomotion_start_s = t


def parse_status(text: str, fallback_t: float, to_record_time=lambda t: t) -> tuple[str, float]:
    """(state, sim time) of a /controller/status text ``"STATE: reason (t=12.345 s)"``
    (``go2_common.heading.parse_controller_status``); a status without that stamp gets
    ``fallback_t`` (the monitor's newest ground-truth time, which trails the transition
    by up to the monitor's lag); ``to_record_time`` maps the stamp onto the record's time
    axis (robot mode: relative to the first stamp)."""
    state, t = parse_controller_status(text)
    return state, (fallback_t if t is None else to_record_time(t))
