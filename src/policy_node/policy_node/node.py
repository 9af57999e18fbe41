"""ROS 2 node ``policy``: the RL policy at 50 Hz on sim time.

Topics:
  subscribes /policy/input/lowstate (go2_msgs/LowState, raw CDR) and /policy/input/ccmpc_output
             (go2_msgs/MpcOutput): the LLC's relay of the LowStates of the policy ticks and of
             the MPC outputs the policy may use (``lowstate_topic``/``mpc_output_topic``;
             "/lowstate" and "/ccmpc/output" take them at 500 Hz from their sources).
             The velocity command is the MPC's (``MpcOutput.command``: /cmd_vel after the
             MPC's ramp and heading hold), so the two controllers track one command.
  publishes  /policy/action (go2_msgs/PolicyAction): tick k, target joint positions a,
             inference time
             /diagnostics (status "policy": the counters of ``stats`` and the sim-time
             window of the actions, once per wall second: go2_common.diagnostics)

Every ``policy_period_ticks`` (10) LowState ticks, at ticks k with k % 10 == 0,
the node builds the observation (``policy_node.observation``, the builder of
training) from the LowState of tick k and the MPC output of tick
``k - mpc_latency_ticks`` (q_ref, contact, phase_time_left, command), runs the TorchScript
actor (one torch thread) and publishes the action tagged k; the LLC uses it from
tick k + 1 (``state_estimator_node`` TimingConfig ``policy_latency_ticks``).

``lockstep`` (the bridge owns time and waits for the LLC, which waits for this
node): the node publishes exactly one action per policy tick.  It waits, up to
``input_timeout_s`` of wall time, for the MPC output of tick k - 1; then it goes on
with the newest older output (counted as ``late_mpc``).  At k = 0 there is no MPC
output yet, and an output that is NOT_READY or holds NaN is not usable either: the
reference is then the default pose with zero contacts and zero phase time left
(the LLC is still standing up).  The first tick is nevertheless answered only once
some MPC output has reached this node (up to ``first_tick_timeout_s``): the stack
starts when the LLC has the answers to tick 0, and outputs the MPC published before
this node's subscription was matched are lost to it (volatile QoS) -- before, the
policy then waited in vain for the output of tick 9 at tick 10, and the run stalled
for ``input_timeout_s`` (about one lockstep trial in 50).  A LowState it cannot use
(NaN, malformed) gives the last good action (the default pose before the first):
never NaN, and the lockstep chain does not stall.  A republished LowState tick (the bridge repeats
tick 0 until the stack answers) is answered again with the same action.

``realtime``: the node uses the newest MPC output if it is valid and at most
``max_mpc_age_ticks`` older than the due one; otherwise, or with an unusable
LowState, it publishes nothing for that tick (it waits until its inputs are present
and valid) and counts it.

The inputs are read as raw CDR (``go2_common.fast_cdr``); a LowState or an MPC output
is decoded only when a policy tick uses it, and the action is published as raw CDR.
Every message a node takes costs it ~0.1 ms of CPU on the development VM (the DDS
delivery and the wake-up), so the relay's 3 messages per policy period instead of 20
leave the policy ~1 ms of CPU per action instead of ~2.5 (docs/performance.md).

The inference time (observation + network + action mapping) is in every message
and its median / p99 / max are logged every ``timing_log_period_s``.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from go2_common.fast_cdr import (decode_lowstate, decode_mpc_output, encode_policy_action,
                                 read_lowstate_tick, read_mpc_output_tick)
from go2_common.diagnostics import CounterWatch, StampWindow
from go2_common.timing import TimingPolicy, is_restart
from go2_common.ros_support import CONTROL_QOS, declare_config, run_tick_node
from go2_common.tick_node import TickNode
from go2_common.types import MpcOutputData, PolicyActionData
from go2_common.names import POLICY_ACTION
from go2_msgs.msg import LowState, MpcOutput, PolicyAction
from policy_node.inference import PolicyInference, lowstate_problem, mpc_reference_problem
from policy_node.node_config import PolicyNodeConfig
from policy_node.observation import OBS_DIM
from policy_node.policy_io import PolicyLoadError, load_policy, resolve_policy_path

#: MPC outputs kept (by tick) for matching.
_MAX_MPC_BUFFER = 50


def _peek_mpc_output(raw: bytes) -> tuple[int, bytes]:
    """(tick, the bytes) of a serialized MpcOutput; CdrLayoutError if it would not decode."""
    return read_mpc_output_tick(raw), raw


def _peek_lowstate(raw: bytes) -> tuple[int, bytes]:
    """(tick, the bytes) of a serialized LowState; CdrLayoutError if it would not decode."""
    return read_lowstate_tick(raw), raw


class PolicyNode(TickNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("policy", **node_kwargs)
        self.cfg: PolicyNodeConfig = declare_config(self, PolicyNodeConfig())
        self.rules = TimingPolicy(self.cfg.mode)
        torch.set_num_threads(1)
        try:
            path = resolve_policy_path(self.cfg.policy, self.cfg.policy_path)
            policy = load_policy(path)
        except PolicyLoadError as exc:
            self.get_logger().fatal(str(exc))
            raise SystemExit(2) from exc
        self.core = PolicyInference(policy)
        for _ in range(3):  # TorchScript optimises on the first calls: not on a control tick
            policy(np.zeros(OBS_DIM, dtype=np.float32))
        self._pub = self.create_publisher(PolicyAction, POLICY_ACTION, CONTROL_QOS)
        # Decoded only on policy ticks (see _on_lowstate).
        self.create_decoded_subscription(LowState, self.cfg.lowstate_topic, _peek_lowstate, self._on_lowstate,
                                         CONTROL_QOS)
        # 500 Hz MPC outputs, of which one in policy_period_ticks is used: kept raw (the tick
        # read after the header and length checks of decode_mpc_output) and decoded when used.
        # In lockstep both inputs wake the node: with /ccmpc/output passive (tick_node),
        # lockstep ran 3x slower (the MPC output of k - 2 often comes after the LowState of
        # k).  Realtime takes the newest output there is when a policy tick's LowState
        # comes, so there it is passive: 500 wake-ups a second fewer.
        self.create_decoded_subscription(MpcOutput, self.cfg.mpc_output_topic, _peek_mpc_output, self._on_mpc,
                                         CONTROL_QOS, wakes=self.rules.inputs_wake)
        self._mpc: dict[int, bytes] = {}  # serialized MpcOutput by tick (see _mpc_record)
        self._pending = None
        self._pending_since = 0.0
        self._last_tick = -1
        self._last_msg: bytes | None = None  # the last /policy/action, serialized
        self._last_timing_log = time.monotonic()
        self.stats = {"published": 0, "fallbacks": 0, "late_mpc": 0, "default_reference": 0,
                      "skipped": 0, "undecodable": self.undecodable}
        self._actions = StampWindow()
        faults = CounterWatch(("fallbacks", "late_mpc", "skipped"))  # WARN while any grows
        self.report_diagnostics("policy", lambda: {
            **{k: v for k, v in self.stats.items() if k != "undecodable"},
            "undecodable": sum(self.undecodable.values()), **self._actions.items()}, faults.check)
        meta = policy.meta
        self.get_logger().info(
            f"{self.cfg.mode} policy {meta.get('method', '?')} from {path} "
            f"({meta.get('iterations', '?')} iterations, {meta.get('env_steps', '?')} env steps); "
            f"the command is the MPC's")

    # ------------------------------------------------------------------ inputs

    def _on_mpc(self, tick_and_raw: tuple[int, bytes]) -> None:
        tick, raw = tick_and_raw
        self._mpc[tick] = raw
        while len(self._mpc) > _MAX_MPC_BUFFER:
            self._mpc.pop(min(self._mpc))
        self._try_process()

    def _on_lowstate(self, tick_and_raw: tuple[int, bytes]) -> None:
        tick, raw = tick_and_raw
        if is_restart(tick, self._last_tick):  # the simulation started over from tick 0
            self.get_logger().warn("LowState ticks restarted; resetting the policy state")
            self.core.reset()
            self.input.reset()
            self._mpc.clear()
            self._pending = None
            self._last_tick = -1
            self._last_msg = None
        if tick == self._last_tick and self._last_msg is not None:
            # A republished tick (the bridge repeats tick 0 until the stack answers): answer
            # again, in case a late subscriber missed the first answer.
            self._pub.publish(self._last_msg)
            return
        if tick <= self._last_tick or tick % self.cfg.policy_period_ticks != 0:
            return
        if self._pending is not None and self._pending.tick == tick:
            return  # the first tick, republished while this node waits: the wait goes on
        # The peek checked what decode_lowstate checks: this does not raise.
        self._pending, self._pending_since = decode_lowstate(raw), time.monotonic()
        self._try_process()

    # ------------------------------------------------------------------ policy tick

    def _mpc_record(self, tick: int) -> MpcOutputData:
        """The MPC output of ``tick`` (which is in ``_mpc``), decoded.  Its bytes passed the
        header and length checks of ``decode_mpc_output`` on arrival, so this does not raise."""
        return decode_mpc_output(self._mpc[tick])

    def _newest_mpc(self, due: int) -> MpcOutputData | None:
        ticks = [t for t in self._mpc if t <= due]
        return self._mpc_record(max(ticks)) if ticks else None

    def _try_process(self, force: bool = False) -> None:
        state = self._pending
        if state is None:
            return
        due = state.tick - self.cfg.mpc_latency_ticks
        if self.rules.waits_for_inputs:
            if due < 0:
                if not self._mpc and not force:
                    return  # the first tick: wait until the MPC's outputs reach this node
                mpc = None  # tick 0: default reference
            elif due in self._mpc:
                mpc = self._mpc_record(due)
            elif not force:
                return  # wait for it (run() enforces the timeout)
            else:
                mpc = self._newest_mpc(due)
                self.stats["late_mpc"] += 1
            self._pending = None
            self._process(state, mpc)
            return
        # realtime: the newest valid inputs, or nothing this tick.
        self._pending = None
        mpc = self._newest_mpc(due)  # the output of tick ``due`` if there, else the newest older
        why = lowstate_problem(state)
        if not why:
            why = mpc_reference_problem(mpc)
            if not why and due - mpc.tick > self.cfg.max_mpc_age_ticks:
                why = f"newest MPC output (tick {mpc.tick}) is {due - mpc.tick} ticks old"
        if why:
            self.stats["skipped"] += 1
            self.get_logger().warn(f"tick {state.tick}: not publishing, waiting for valid inputs ({why})",
                                   throttle_duration_sec=2.0)
            return
        self._process(state, mpc)

    def _process(self, state, mpc: MpcOutputData | None) -> None:
        result = self.core.step(state, mpc)
        if not result.ok:
            self.stats["fallbacks"] += 1
            self.get_logger().warn(f"tick {state.tick}: {result.reason}; publishing the last good action",
                                   throttle_duration_sec=1.0)
        if not result.used_mpc_reference:
            self.stats["default_reference"] += 1
        target = result.target
        if not np.all(np.isfinite(target)):  # cannot happen (core guarantees it): belt and braces
            target = self.core.fallback_target()
        msg = encode_policy_action(PolicyActionData(
            tick=state.tick, stamp=state.stamp, action=target, inference_time_ms=result.inference_time_ms))
        self._pub.publish(msg)
        self._last_msg = msg
        self._last_tick = state.tick
        self.stats["published"] += 1
        self._actions.add(state.stamp)

    def _log_timing(self) -> None:
        period = self.cfg.timing_log_period_s
        now = time.monotonic()
        if period <= 0 or now - self._last_timing_log < period:
            return
        self._last_timing_log = now
        t = self.core.timing_summary()
        if t:
            self.get_logger().info(
                f"inference {t['median_ms']:.3f} ms median, {t['p99_ms']:.3f} p99, {t['max_ms']:.3f} max; "
                f"{self.stats}")

    def run(self, executor) -> None:
        while self.running():
            self.spin_ticks(0.05, executor)
            self.spin_others(executor)
            first = self._last_tick < 0
            timeout = self.cfg.first_tick_timeout_s if first else self.cfg.input_timeout_s
            if self._pending is not None and time.monotonic() - self._pending_since > timeout:
                due = self._pending.tick - self.cfg.mpc_latency_ticks
                if first and due < 0:
                    what = "no MPC output has arrived"
                else:
                    what = f"MPC output {due} not there"
                self.get_logger().warn(
                    f"tick {self._pending.tick}: {what} after {timeout} s; going on with the newest one",
                    throttle_duration_sec=1.0)
                self._try_process(force=True)
            self._log_timing()


def main(args=None) -> None:
    run_tick_node(PolicyNode, args)


if __name__ == "__main__":
    main()
