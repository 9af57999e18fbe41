"""ROS 2 node of the chance-constrained MPC (500 Hz).

Topics:
  subscribes /state_estimate (go2_msgs/EstimatedState, which carries the measured joint
             positions of its tick and the start of LOCOMOTION, for the command ramp and
             the heading hold: go2_common.command_input), /cmd_vel (geometry_msgs/Twist,
             reliable volatile QoS; clamped to the dataset grid with a warning)
  publishes  /ccmpc/output (go2_msgs/MpcOutput): one per estimate tick k, tagged k, with the
             command it tracks (which the policy observes)
             /ccmpc/markers (visualization_msgs/MarkerArray: forces, foot references, the
             predicted CoM path; every ``markers_every_ticks``, ccmpc_node.markers), while
             something reads them
  parameters the CcmpcConfig and CcmpcNodeConfig fields; ``LIVE_PARAMETERS`` may change while
             it runs (``ros2 param set /ccmpc chance.alpha 0.99``), the others are refused
             with the reason
             /diagnostics (status "ccmpc": the counters of ``stats``, the cycle time's
             p50/p99 over the run, ``cycle_ms_p50``/``cycle_ms_p99``, and the sim-time
             window of the outputs, once per wall second: go2_common.diagnostics)

/state_estimate is read as raw CDR and /ccmpc/output written as raw CDR with
``go2_common.fast_cdr`` (a message that does not decode is counted in ``undecodable``).

The MPC solves tick k from the estimate of k alone (it carries the measured joint
angles of its tick, so one 500 Hz message wakes the node per tick).  In ``lockstep`` mode every
estimate is solved in order, as it arrives; in ``realtime`` mode the node first takes
every message that is waiting and then solves only the newest tick, so that a
backlog (a cycle that ran over its 2 ms) is skipped instead of worked through in
order, which would leave the MPC further behind with each tick (each skipped tick
counts as a deadline miss).  An estimate of the tick solved last that comes again (the
estimator resends the one of tick 0 while the stack starts) is answered again with
the same output, for a subscriber (the policy) that was not matched the first time.
The controller itself never raises: failures give fallback outputs with their status
(go2_msgs/MpcOutput.STATUS_*).
"""

from __future__ import annotations

import numpy as np

from go2_common.fast_cdr import decode_estimated_state, encode_mpc_output
from go2_common.kinematics import Go2Model
from go2_common.command_input import CommandInput
from go2_common.config import flatten
from go2_common.diagnostics import CounterWatch, CycleTimeHistogram, StampWindow
from go2_common.timing import TimingPolicy, is_restart
from go2_common.ros_support import CONTROL_QOS, STREAM_QOS, accept_live_changes, declare_config, run_tick_node
from go2_common.tick_node import TickNode
from go2_common.types import EstimatedStateData
from go2_common.names import MPC_MARKERS, MPC_OUTPUT, STATE_ESTIMATE
from go2_msgs.msg import EstimatedState, MpcOutput
from visualization_msgs.msg import MarkerArray
from ccmpc_node.config import CcmpcConfig
from ccmpc_node.node_config import CcmpcNodeConfig
from ccmpc_node.controller import BaseState, CcmpcController
from ccmpc_node.markers import plan_markers

#: Parameters ``ros2 param set`` may change while the node runs (the chance constraints and
#: the external-force estimate: they change the tightening and the dynamics' right-hand
#: side, not the QP's structure); the others are refused.
LIVE_PARAMETERS = ("chance.chance_constrained", "chance.alpha", "chance.max_tightening",
                   "chance.sigma_multiplier", "external_force.enabled", "external_force.time_constant_s",
                   "external_force.max_force_n")
#: Keep this many unsolved estimates (realtime: a backlog is skipped; lockstep: one at most).
_MAX_BUFFER = 50


class CcmpcNode(TickNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("ccmpc", **node_kwargs)
        self.node_cfg: CcmpcNodeConfig = declare_config(self, CcmpcNodeConfig())
        self.rules = TimingPolicy(self.node_cfg.mode)
        self.controller = CcmpcController.from_model(declare_config(self, CcmpcConfig(), live=LIVE_PARAMETERS),
                                                     Go2Model())
        warm_up_s = self.controller.warm_up()  # not in the first control tick (see warm_up)
        accept_live_changes(self, self.controller.cfg, LIVE_PARAMETERS, self._apply_live_config)
        self.input = CommandInput(self, self.node_cfg.cmd_vel, self.node_cfg.heading,
                                  self.node_cfg.command_ramp, on_change=self._check_command_clamp)
        self._check_command_clamp(self.input.command)
        self._pub = self.create_publisher(MpcOutput, MPC_OUTPUT, CONTROL_QOS)
        self._pub_markers = self.create_publisher(MarkerArray, MPC_MARKERS, STREAM_QOS)
        self.create_decoded_subscription(EstimatedState, STATE_ESTIMATE, decode_estimated_state,
                                         self._on_estimate, CONTROL_QOS)
        self._estimates: dict[int, object] = {}
        self._last_solved = -1
        self._last_output: bytes | None = None  # the last /ccmpc/output, serialized
        self.stats = {"solved": 0, "fallbacks": 0, "skipped_ticks": 0, "undecodable": self.undecodable}
        self._cycles = CycleTimeHistogram()
        self._outputs = StampWindow()
        # WARN while QP fallbacks happen or (realtime) more than 1 % of the ticks are skipped.
        fallbacks, skipped = CounterWatch(("fallbacks",)), CounterWatch(("skipped_ticks",), "solved", 0.01)
        self.report_diagnostics("ccmpc", self._diagnostic_values, lambda v: max(
            fallbacks.check(v), skipped.check(v), key=lambda status: status[0]))
        defaults = flatten(CcmpcConfig())
        changed = {k: v for k, v in flatten(self.controller.cfg).items() if defaults.get(k) != v}
        if changed:
            self.get_logger().info("CCMPC parameters other than the defaults: "
                                   + ", ".join(f"{k}={v}" for k, v in sorted(changed.items())))
        self.get_logger().info(
            f"{self.node_cfg.mode} CCMPC: {'chance-constrained' if self.controller.cfg.chance.chance_constrained else 'nominal'}, "
            f"horizon {self.controller.cfg.mpc.horizon} x {self.controller.cfg.mpc.dt} s, "
            f"command {self.input.command.tolist()}; warm-up's first cycle {1e3 * warm_up_s:.0f} ms")

    # ------------------------------------------------------------------ inputs

    def _apply_live_config(self, cfg: CcmpcConfig) -> None:
        self.controller.set_chance_config(cfg.chance)
        self.controller.set_external_force_config(cfg.external_force)

    def _check_command_clamp(self, command: np.ndarray) -> None:
        clamped, was_clamped = self.controller.clamp_command(command)
        if was_clamped:
            self.get_logger().warn(
                f"command {command.tolist()} is outside the dataset grid ({self.controller.cfg.command_limits}); "
                f"using {np.round(clamped, 3).tolist()}")

    def _fresh(self, tick: int) -> bool:
        """False for a tick already solved (the bridge republishes tick 0 at start-up; solving
        it twice would change the controller's internal state and the run)."""
        if is_restart(tick, self._last_solved):  # the simulation started over from tick 0
            self.get_logger().warn("ticks restarted; resetting the MPC")
            self.controller.reset()
            self.input.reset()
            self._last_solved = -1
            self._last_output = None
            self._estimates.clear()
        return tick > self._last_solved

    def _on_estimate(self, est: EstimatedStateData) -> None:
        if not self._fresh(est.tick):
            if est.tick == self._last_solved and self._last_output is not None:
                self._pub.publish(self._last_output)  # a resent estimate: answer again
            return
        self._estimates[est.tick] = est
        self._prune(self._estimates)
        if self.rules.answers_on_arrival:
            self._solve_ready()

    @staticmethod
    def _prune(buffer: dict) -> None:
        while len(buffer) > _MAX_BUFFER:
            buffer.pop(min(buffer))

    # ------------------------------------------------------------------ solve

    def _solve_ready(self) -> None:
        ready = sorted(self._estimates)
        if not ready:
            return
        if self.rules.newest_only and len(ready) > 1:
            self.stats["skipped_ticks"] += len(ready) - 1
            for tick in ready[:-1]:
                self._estimates.pop(tick)
            ready = ready[-1:]
        for tick in ready:
            est = self._estimates.pop(tick)
            command = self.input.at(est.stamp, float(est.rpy[2]), est.locomotion_since)
            out = self.controller.step(BaseState.from_estimate(est), est.joint_positions, command, est.stamp)
            self._last_solved = tick
            record = out.to_record(tick, est.stamp)
            record.solve_time_ms = 1e3 * out.cycle_time_s  # end-to-end: state in -> tau_ff out
            record.command = command  # what the policy observes
            self._last_output = encode_mpc_output(record)
            self._pub.publish(self._last_output)
            self._cycles.add(record.solve_time_ms)
            self._outputs.add(est.stamp)
            every = self.node_cfg.markers_every_ticks
            # Built only for a reader (a viewer, a recorder): ~1 ms of Python message work.
            if every and tick % every == 0 and self._pub_markers.get_subscription_count():
                self._pub_markers.publish(plan_markers(out.grf_world, out.contact, out.foot_position_ref,
                                                       out.state_horizon, est.stamp))
            if out.status.is_fallback:
                self.stats["fallbacks"] += 1
                self.get_logger().warn(f"tick {tick}: MPC fallback ({out.status.name}: {out.detail})",
                                       throttle_duration_sec=1.0)
            else:
                self.stats["solved"] += 1

    def _diagnostic_values(self) -> dict:
        return {**{k: v for k, v in self.stats.items() if k != "undecodable"},
                "undecodable": sum(self.undecodable.values()),
                "cycle_ms_p50": self._cycles.percentile(50), "cycle_ms_p99": self._cycles.percentile(99),
                **self._outputs.items()}

    def run(self, executor) -> None:
        while self.running():
            taken = self.spin_ticks(0.05, executor)
            if taken and self.rules.newest_only:
                self._solve_ready()  # after the whole queue was taken: the newest tick only
            self.spin_others(executor)


def main(args=None) -> None:
    run_tick_node(CcmpcNode, args)


if __name__ == "__main__":
    main()
