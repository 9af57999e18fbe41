"""ROS 2 node of the main control thread: Kalman state estimator + low-level controller.

Topics:
  subscribes /lowstate (go2_msgs/LowState), /ccmpc/output (go2_msgs/MpcOutput),
             /policy/action (go2_msgs/PolicyAction)
  publishes  /lowcmd (go2_msgs/LowCmd), /state_estimate (go2_msgs/EstimatedState),
             /policy/input/lowstate and /policy/input/ccmpc_output (the relay of the policy's
             inputs at its rate, TimingConfig.relay_policy_inputs: raw copies of the LowStates
             of policy ticks and of the MPC outputs the policy may use),
             /odom (nav_msgs/Odometry), /tf (tf2_msgs/TFMessage: odom -> base_link) and
             /joint_states (sensor_msgs/JointState, 12 named joints), every ``odom_every_ticks``, /controller/status (std_msgs/String "STATE: reason (t=SIM_TIME s)",
             latched, one per transition), /diagnostics (diagnostic_msgs/DiagnosticArray,
             status "state_estimator": the counters of ``stats`` and the sim-time window
             of the commands sent, once per wall second: go2_common.diagnostics)

The 500 Hz topics travel as raw CDR (``go2_common.fast_cdr``): /lowstate,
/ccmpc/output and /policy/action are decoded with it, /lowcmd and /state_estimate
encoded with it (a message that does not decode is counted in ``undecodable``).

Every /lowstate tick k gets exactly one /lowcmd of tick k.  In ``lockstep`` mode
the node first waits (up to ``input_timeout_s`` wall; at tick 0, when every node
must answer for the first time, ``first_tick_timeout_s``) for the inputs due at k:
the MPC output of tick ``k - mpc_latency_ticks`` and, for the policy
controllers, the action of the last policy tick ``<= k - policy_latency_ticks``
(policy ticks are multiples of ``policy_period_ticks``), and uses exactly those: an
input that arrives earlier than it is due (the MPC output of k - 1 may beat the
LowState of k) waits until the tick it is due for.  That makes runs independent
of CPU speed.  In ``realtime`` mode it uses what has arrived, counts the
inputs that were late (deadline misses), and sends the estimate of a tick before
it computes that tick's command (the MPC's deadline is the tight one; the bridge
takes the command only at its next step).
"""

from __future__ import annotations

import time

from nav_msgs.msg import Odometry
from sensor_msgs.msg import JointState
from tf2_msgs.msg import TFMessage
from std_msgs.msg import String
from std_srvs.srv import Trigger

from go2_common import unitree_interface
from go2_common.constants import CONTROL_DT
from go2_common.heading import OPERATOR_REQUEST
from go2_common.fast_cdr import (decode_lowstate, decode_mpc_output, decode_policy_action,
                                 encode_estimate_odometry, encode_estimated_state, encode_lowcmd,
                                 encode_lowstate)
from go2_common.conversions import estimate_to_tf, lowstate_to_joint_states
from go2_common.diagnostics import ERROR, CounterWatch, StampWindow
from go2_common.names import (CONTROLLER_STATUS, JOINT_STATES, LOWCMD, LOWSTATE, MPC_OUTPUT, ODOM,
                              POLICY_ACTION, POLICY_INPUT_LOWSTATE, POLICY_INPUT_MPC_OUTPUT,
                              STATE_ESTIMATE, TF)
from go2_common.timing import TimingPolicy, is_restart
from go2_common.ros_support import (CONTROL_QOS, LATCHED_QOS, ROBOT_READER_QOS, STREAM_QOS, accept_live_changes,
                                    declare_config, run_tick_node)
from go2_common.tick_node import TickNode
from go2_common.types import MpcOutputData, PolicyActionData
from go2_msgs.msg import EstimatedState, LowCmd, LowState, MpcOutput, PolicyAction
from state_estimator_node.config import (LIVE_GAIN_RANGES, RobotInterfaceConfig, StateEstimatorConfig,
                                         TimingConfig)
from state_estimator_node.core import ControlCore
from state_estimator_node.safety import SafetyState


#: Lockstep inputs held for later ticks at most (a few ticks' worth are in flight).
_MAX_INBOX = 50


class StateEstimatorNode(TickNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("state_estimator", **node_kwargs)
        self.timing: TimingConfig = declare_config(self, TimingConfig())
        self.rules = TimingPolicy(self.timing.mode)
        self.robot = declare_config(self, RobotInterfaceConfig())
        self._unitree = self.robot.interface == "unitree"
        config = declare_config(self, StateEstimatorConfig(), live=tuple(LIVE_GAIN_RANGES), ranges=LIVE_GAIN_RANGES)
        if self._unitree:
            if not self.rules.paced_by_wall_clock:
                raise ValueError("interface 'unitree' runs in realtime mode only (the robot's "
                                 "LowStates carry no tick to step in lockstep with)")
            # Foot forces there are sensor counts (0 in Unitree's simulator): contact comes
            # from the gait schedule.
            config.contact.use_foot_force = False
        self.core = ControlCore(config, mpc_latency_ticks=self.timing.mpc_latency_ticks)
        accept_live_changes(self, config, tuple(LIVE_GAIN_RANGES),
                            lambda c: self.core.safety.llc.set_gains(c.llc.kp, c.llc.kd))
        self._uses_policy = self.core.safety.needs_policy
        if self._unitree and self._uses_policy and not self.timing.relay_policy_inputs:
            raise ValueError("interface 'unitree' needs relay_policy_inputs: the policy reads "
                             "go2_msgs LowStates, which only the relay makes")
        if self._unitree:
            from unitree_go.msg import LowCmd as RobotLowCmd, LowState as RobotLowState  # noqa: PLC0415
            self._encode_cmd = unitree_interface.encode_lowcmd
            self._pub_cmd = self.create_publisher(RobotLowCmd, LOWCMD, CONTROL_QOS)
        else:
            self._encode_cmd = encode_lowcmd
            self._pub_cmd = self.create_publisher(LowCmd, LOWCMD, CONTROL_QOS)
        self._pub_est = self.create_publisher(EstimatedState, STATE_ESTIMATE, CONTROL_QOS)
        self._pub_odom = self.create_publisher(Odometry, ODOM, STREAM_QOS)
        # For RViz / Foxglove, at the /odom rate: odom -> base_link, and the measured joints
        # (go2_tools' robot_state_publisher turns them into the legs' frames).
        self._pub_tf = self.create_publisher(TFMessage, TF, STREAM_QOS)
        self._pub_joints = self.create_publisher(JointState, JOINT_STATES, STREAM_QOS)
        self._pub_status = self.create_publisher(String, CONTROLLER_STATUS, LATCHED_QOS)
        # With the relay (TimingConfig.relay_policy_inputs) the raw bytes are kept too.
        self._relay = self._uses_policy and self.timing.relay_policy_inputs
        if self._relay:
            self._pub_policy_state = self.create_publisher(LowState, POLICY_INPUT_LOWSTATE, CONTROL_QOS)
            self._pub_policy_mpc = self.create_publisher(MpcOutput, POLICY_INPUT_MPC_OUTPUT, CONTROL_QOS)
        # unitree: the time origin of the ticks made from arrival times, and the last arrival.
        self._robot_t0: float | None = None
        self._robot_tick = -1
        self._last_arrival = time.monotonic()
        self._watchdog_sent = 0.0
        if self._unitree:
            self.create_decoded_subscription(RobotLowState, LOWSTATE, self._decode_robot_lowstate,
                                             self._on_lowstate_sample, ROBOT_READER_QOS)
        else:
            self.create_decoded_subscription(LowState, LOWSTATE, self._decode_lowstate,
                                             self._on_lowstate_sample, CONTROL_QOS)
        # Lockstep waits for the MPC output and the action due at a tick, so they wake the
        # node.  Realtime uses whatever has arrived when a LowState comes: there they are
        # passive (tick_node), taken on the LowState's wake-up -- one wake-up per tick
        # instead of two, ~70 us of CPU each on this machine.
        inputs_wake = self.rules.inputs_wake
        self.create_decoded_subscription(MpcOutput, MPC_OUTPUT, self._decode_mpc_output,
                                         self._on_mpc_sample, CONTROL_QOS, wakes=inputs_wake)
        self.create_decoded_subscription(PolicyAction, POLICY_ACTION, decode_policy_action,
                                         self._on_policy, CONTROL_QOS, wakes=inputs_wake)
        self._pending = None  # LowStateData waiting for its inputs (lockstep)
        self._pending_since = 0.0
        self._mpc_tick = -1  # newest MPC output tick received
        self._policy_tick = -1
        # Lockstep: inputs wait here until a tick they are due for is processed (see _feed_due).
        self._mpc_inbox: list[MpcOutputData] = []
        self._policy_inbox: list[PolicyActionData] = []
        self._last_tick = -1
        self._answered: bytes | None = None  # the /lowcmd of the last tick (re-sent if asked again)
        self._early_estimate: bytes | None = None  # EstimatedState of the first tick, resent while it waits
        self._estimated_tick: int | None = None  # tick whose estimate was computed before its command
        self.stats = {"ticks": 0, "input_timeouts": 0, "late_mpc": 0, "late_policy": 0,
                      "skipped_lowstates": 0, "repeated_inputs": 0,
                      "lowstate_crc_rejects": 0, "watchdog_damping_commands": 0,
                      "undecodable": self.undecodable}
        self._commands = StampWindow()  # sim-time window of the /lowcmd sent
        self._late = CounterWatch(("late_mpc", "late_policy", "skipped_lowstates"), "ticks", 0.01)
        self._timeouts = CounterWatch(("input_timeouts",))
        self.report_diagnostics("state_estimator", lambda: {
            **{k: v for k, v in self.stats.items() if k != "undecodable"},
            "undecodable": sum(self.undecodable.values()), "state": str(self.core.state),
            "policy_fallback_ticks": self.core.safety.policy_fallback_ticks,
            "mpc_shifted_ticks": self.core.safety.mpc_shifted_ticks,
            **self._commands.items()}, self._diagnostic_level)
        for name in ("stand_up", "start_locomotion", "damp", "reset", "e_stop", "rearm"):
            self.create_service(Trigger, f"~/{name}", self._service(getattr(self, f"_request_{name}")))
        self._publish_status(f"{self.core.state}: node started ({self.core.safety.variant}, "
                             f"{self.timing.mode})")
        self.get_logger().info(f"controller {self.core.safety.variant}, {self.timing.mode} mode")

    # ------------------------------------------------------------------ operator services

    def _service(self, request):
        """A std_srvs/Trigger callback around ``request() -> (success, message)``."""
        def callback(_request, response):
            response.success, response.message = request()
            self.get_logger().info(f"service: {response.message}")
            return response
        return callback

    def _request_stand_up(self) -> tuple[bool, str]:
        state = self.core.state
        if state is SafetyState.DAMPING:
            return False, "stand-up refused: the robot is damped; call reset first"
        refused = self.core.safety.request_stand_up()
        return (False, f"stand-up refused: {refused}") if refused else (True, f"stand-up requested (from {state})")

    def _request_start_locomotion(self) -> tuple[bool, str]:
        state = self.core.state
        if state is not SafetyState.HOLD:
            return False, f"locomotion starts from HOLD (standing); the robot is in {state}"
        self.core.safety.request_locomotion()
        return True, "locomotion requested (starts once the MPC and policy inputs are fresh)"

    def _request_damp(self) -> tuple[bool, str]:
        self.core.safety.request_damping(f"damp requested {OPERATOR_REQUEST}")
        return True, f"damping requested (from {self.core.state})"

    def _request_reset(self) -> tuple[bool, str]:
        state = self.core.state
        if state is not SafetyState.DAMPING:
            return False, f"reset applies to DAMPING; the robot is in {state}"
        refused = self.core.safety.request_reset()
        return (False, f"reset refused: {refused}") if refused else (True, "reset requested: DAMPING -> PASSIVE")

    def _request_e_stop(self) -> tuple[bool, str]:
        self.core.safety.request_e_stop(f"e-stop {OPERATOR_REQUEST}")
        return True, f"e-stop: damping, latched until rearm (from {self.core.state})"

    def _request_rearm(self) -> tuple[bool, str]:
        if not self.core.safety.rearm():
            return False, "no e-stop latched"
        return True, "e-stop released; the robot stays damped until reset"

    # ------------------------------------------------------------------ inputs

    @staticmethod
    def _decode_lowstate(raw: bytes):
        return decode_lowstate(raw), raw

    def _decode_robot_lowstate(self, raw: bytes):
        """A unitree_go LowState, stamped with this machine's clock; its tick counts 2 ms
        control ticks since the first one arrived (a lost sample skips a tick, as it would
        in the simulation).  The relay encodes it as a go2_msgs LowState on policy ticks."""
        now = time.time()
        if self._robot_t0 is None:
            self._robot_t0 = now
        tick = max(self._robot_tick + 1, round((now - self._robot_t0) / CONTROL_DT))
        try:
            state = unitree_interface.decode_lowstate(raw, tick, now, self.robot.check_lowstate_crc)
        except unitree_interface.UnitreeCrcError:
            self.stats["lowstate_crc_rejects"] += 1
            raise
        self._robot_tick = tick
        self._last_arrival = time.monotonic()
        return state, None  # go2_msgs bytes for the relay: made only on policy ticks

    @staticmethod
    def _decode_mpc_output(raw: bytes):
        return decode_mpc_output(raw), raw

    def _on_lowstate_sample(self, sample) -> None:
        state, raw = sample  # raw: the go2_msgs LowState bytes; None from the unitree interface
        if self._relay and state.tick % self.timing.policy_period_ticks == 0:
            # As it arrives (republished ticks too): the policy works in parallel with this tick.
            self._pub_policy_state.publish(raw if raw is not None else encode_lowstate(state))
        self._on_lowstate(state)

    def _on_mpc_sample(self, sample) -> None:
        data, raw = sample
        if self._relay and self._policy_uses(data.tick):
            self._pub_policy_mpc.publish(raw)
        self._on_mpc(data)

    def _policy_uses(self, mpc_tick: int) -> bool:
        """Whether the policy may use the MPC output of ``mpc_tick`` (the relay's rule): the
        one due at a policy tick, the one before it (realtime, if the due one is late),
        and that of tick 0 (the policy starts once an MPC output has reached it)."""
        t = self.timing
        ahead = (mpc_tick + t.policy_mpc_latency_ticks) % t.policy_period_ticks
        return mpc_tick == 0 or ahead in (0, t.policy_period_ticks - 1)

    def _on_lowstate(self, state) -> None:
        if state.tick <= self._last_tick:
            if is_restart(state.tick, self._last_tick):  # the simulation started over from tick 0
                self.get_logger().warn("LowState ticks restarted; resetting the estimator")
                self.core.reset()
                self._last_tick = -1
                self._early_estimate = None
                self._mpc_inbox.clear()
                self._policy_inbox.clear()
                self._mpc_tick = self._policy_tick = -1
            elif state.tick == self._last_tick and self._answered is not None:
                self._pub_cmd.publish(self._answered)  # a republished tick: answer again
                return
            else:
                return
        if self._pending is not None and state.tick == self._pending.tick:
            # The bridge republishes tick 0 until it is answered: resend what the MPC
            # needs to answer it, in case the MPC was not listening the first time.
            if self._early_estimate is not None:
                self._pub_est.publish(self._early_estimate)
            return
        if self.rules.newest_only:
            # Realtime: answer only the newest LowState once the queue is drained (in run());
            # an older one still waiting is a tick this node could not keep up with.
            if self._pending is not None:
                self.stats["skipped_lowstates"] += 1
            self._pending, self._pending_since = state, time.monotonic()
            return
        # A newer LowState while one waits (the bridge stepped on after its own timeout)
        # takes its place but not its clock: the wait for the inputs began with the first,
        # and restarting it would never let the input timeout fire.
        since = self._pending_since if self._pending is not None else time.monotonic()
        self._pending, self._pending_since = state, since
        if self._last_tick < 0:
            self._estimate_first_tick(state)
        self._try_process()

    def _estimate_first_tick(self, state) -> None:
        """The first tick: no MPC output exists yet, so the LLC waits for the MPC's answer to
        THIS tick (see ``_due``); the MPC needs this tick's estimate for that, so it goes out
        before the command.  (From then on the estimate of tick k uses MPC output k - 1.)"""
        estimate = self.core.on_lowstate(state)
        self._estimated_tick = state.tick
        if estimate is not None:
            self._early_estimate = encode_estimated_state(estimate)
            self._pub_est.publish(self._early_estimate)

    def _on_mpc(self, data: MpcOutputData) -> None:
        if data.tick == self._mpc_tick:
            # The MPC answers a resent estimate (tick 0, at start-up) again: nothing new.
            self.stats["repeated_inputs"] += 1
            return
        if self.rules.feeds_due_inputs:
            self._mpc_inbox.append(data)
        else:
            self.core.on_mpc_output(data)
        self._mpc_tick = max(self._mpc_tick, data.tick)
        self._try_process()

    def _on_policy(self, data: PolicyActionData) -> None:
        if data.tick == self._policy_tick:
            # The policy answers a republished LowState (tick 0, at start-up) again.
            self.stats["repeated_inputs"] += 1
            return
        if self.rules.feeds_due_inputs and self._uses_policy:
            self._policy_inbox.append(data)
        else:
            self.core.on_policy_action(data)
        self._policy_tick = max(self._policy_tick, data.tick)
        self._try_process()

    def _feed_due(self, mpc_due: int, policy_due: int) -> None:
        """Lockstep: hand the core the inputs of ticks <= the due ones (in arrival order), not
        newer ones.  The MPC output of tick k - 1 can arrive before the LowState of tick k
        (the MPC and the bridge race); used at once, it would make tick k depend on that
        race, i.e. on CPU speed and load.  (An inbox that grows past ``_MAX_INBOX`` -- inputs
        far ahead of the ticks, which a sane stack does not send -- is fed regardless.)"""
        for inbox, due, feed in ((self._mpc_inbox, mpc_due, self.core.on_mpc_output),
                                 (self._policy_inbox, policy_due, self.core.on_policy_action)):
            if not inbox:
                continue
            keep = []
            for item in inbox:
                if isinstance(item.tick, int) and item.tick > due and len(inbox) <= _MAX_INBOX:
                    keep.append(item)
                else:
                    feed(item)
            inbox[:] = keep

    # ------------------------------------------------------------------ tick

    def _due(self, tick: int) -> tuple[int, int]:
        """(MPC tick, policy tick) the LLC needs at ``tick``; -1 where nothing is due.

        Tick k needs the MPC output of k - latency and the action of the last policy tick
        <= k - latency; the first tick (0), for which nothing earlier exists, needs the
        answers to tick 0 itself, so the stack starts only once every node is listening.
        """
        t = self.timing
        mpc_due = max(tick - t.mpc_latency_ticks, 0)
        pol = max(tick - t.policy_latency_ticks, 0)
        policy_due = (pol // t.policy_period_ticks) * t.policy_period_ticks if self._uses_policy else -1
        return mpc_due, policy_due

    def _report_gone_producers(self) -> None:
        """After an input timeout: an input whose node has left the graph (no publisher) is a
        fault at once -- the MPC or the policy process died -- rather than after its age
        limit, which in lockstep would take one input timeout per tick."""
        needed = ((MPC_OUTPUT, "MPC", self.core.safety.needs_mpc),
                  (POLICY_ACTION, "policy", self._uses_policy))
        for topic, name, needed_now in needed:
            topic = self.resolve_topic_name(topic)  # with the namespace and any remap
            if needed_now and self.count_publishers(topic) == 0:
                self.core.safety.report_fault(f"{name} node gone (no publisher on {topic})")

    def _try_process(self, force: bool = False) -> None:
        state = self._pending
        if state is None:
            return
        mpc_due, policy_due = self._due(state.tick)
        missing_mpc = self._mpc_tick < mpc_due
        missing_policy = self._policy_tick < policy_due
        # Damped (after the start), the command needs no input: a lockstep LLC does not wait
        # for inputs then (a dead MPC would otherwise hold every tick for input_timeout_s).
        damped = self.core.state is SafetyState.DAMPING and self._last_tick >= 0
        if self.rules.waits_for_inputs and (missing_mpc or missing_policy) and not force and not damped:
            return  # wait for them (the main loop enforces the timeout)
        if self.rules.counts_late:
            self.stats["late_mpc"] += int(missing_mpc and mpc_due > 0)
            self.stats["late_policy"] += int(missing_policy and policy_due > 0)
        self._pending = None
        if self.rules.feeds_due_inputs:
            self._feed_due(mpc_due, policy_due)
        self._process(state)

    def _process(self, state) -> None:
        if self.rules.estimate_first:
            self._process_estimate_first(state)
            return
        if self._estimated_tick == state.tick:  # the first tick: estimated (and sent) already
            out_cmd, estimate = self.core.step(state.stamp), None
            out_cmd.tick = state.tick
        else:
            out = self.core.control_tick(state)
            out_cmd, estimate = out.command, out.estimate
        self._early_estimate, self._estimated_tick = None, None
        self._answered = self._encode_cmd(out_cmd)
        self._pub_cmd.publish(self._answered)  # first: the bridge waits for it
        if estimate is not None:
            self._pub_est.publish(encode_estimated_state(estimate))
        self._finish_tick(state, estimate)

    def _process_estimate_first(self, state) -> None:
        """Realtime: the estimate goes out before the command is computed.  The MPC's
        deadline (its output of k before the LLC's tick k + ``mpc_latency_ticks``) is the
        tight one -- the MPC needs most of each tick's CPU and falls behind when it starts
        late -- while the bridge only takes the command at its next 2 ms step, so the
        command can wait for the estimate's encoding and sending."""
        accepted, estimate = self.core.estimate_tick(state)
        if estimate is not None:
            self._pub_est.publish(encode_estimated_state(estimate))
        out = self.core.command_tick(state, accepted, estimate)
        self._answered = self._encode_cmd(out.command)
        self._pub_cmd.publish(self._answered)
        self._finish_tick(state, estimate)

    def _finish_tick(self, state, estimate) -> None:
        """After the tick's command and estimate went out: bookkeeping, /odom, transitions."""
        self._last_tick = state.tick
        self.stats["ticks"] += 1
        self._commands.add(state.stamp)
        if estimate is not None and state.tick % self.timing.odom_every_ticks == 0:
            self._pub_odom.publish(encode_estimate_odometry(estimate))
            self._pub_tf.publish(TFMessage(transforms=[estimate_to_tf(estimate)]))
            self._pub_joints.publish(lowstate_to_joint_states(state))
        self._finish_transitions()

    def _finish_transitions(self) -> None:
        """Log and publish the state machine's new transitions and rejections."""
        for tr in self.core.safety.pop_transitions():
            text = f"{tr.to_state}: {tr.reason}"
            self.get_logger().info(f"t={tr.time:.3f} s {tr.from_state} -> {text}")
            self._publish_status(f"{text} (t={tr.time:.3f} s)")
        for rej in self.core.safety.pop_rejections():
            self.get_logger().warn(f"rejected input: {rej.reason}", throttle_duration_sec=1.0)

    def _diagnostic_level(self, values: dict) -> tuple[bytes, str]:
        """ERROR while the safety stop damps the motors; WARN while inputs come late (more than
        1 % of the ticks) or time out; else OK."""
        late, timeouts = self._late.check(values), self._timeouts.check(values)
        if self.core.safety.state is SafetyState.DAMPING:
            return ERROR, f"safety stop: {self.core.safety.transitions[-1].reason}"
        return max(late, timeouts, key=lambda status: status[0])

    def _publish_status(self, text: str) -> None:
        self._pub_status.publish(String(data=text))

    def _watchdog(self) -> None:
        """unitree: no LowState for ``lowstate_watchdog_s``: send the state machine's command
        for now (the stale LowState puts it in DAMPING), again every ``lowstate_watchdog_s``."""
        now = time.monotonic()
        silence = now - self._last_arrival
        if self._robot_t0 is None or silence < self.robot.lowstate_watchdog_s:
            return
        if now - self._watchdog_sent < self.robot.lowstate_watchdog_s:
            return
        if self.stats["watchdog_damping_commands"] == 0 or silence < 2 * self.robot.lowstate_watchdog_s:
            self.get_logger().warn(f"no LowState for {silence * 1e3:.0f} ms: damping")
        self._watchdog_sent = now
        self.stats["watchdog_damping_commands"] += 1
        self._pub_cmd.publish(self._encode_cmd(self.core.step(time.time())))
        self._finish_transitions()

    def run(self, executor) -> None:
        # unitree: wake at least twice per watchdog period.
        wait_s = min(0.05, 0.5 * self.robot.lowstate_watchdog_s) if self._unitree else 0.05
        while self.running():
            self.spin_ticks(wait_s, executor)
            if self._unitree:
                self._watchdog()
            if self.rules.newest_only:
                self._try_process()
            self.spin_others(executor)
            timeout = (self.timing.first_tick_timeout_s if self._last_tick < 0
                       else self.timing.input_timeout_s)
            if self._pending is not None and time.monotonic() - self._pending_since > timeout:
                self.stats["input_timeouts"] += 1
                self._report_gone_producers()
                mpc_due, policy_due = self._due(self._pending.tick)
                self.get_logger().warn(
                    f"tick {self._pending.tick}: inputs not there after {timeout} s "
                    f"(MPC output {mpc_due}: {'ok' if self._mpc_tick >= mpc_due else 'missing'}, "
                    f"policy action {policy_due}: {'ok' if self._policy_tick >= policy_due else 'missing'}); "
                    "going on without them", throttle_duration_sec=1.0)
                self._try_process(force=True)


def main(args=None) -> None:
    run_tick_node(StateEstimatorNode, args)


if __name__ == "__main__":
    main()
