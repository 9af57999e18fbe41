"""ROS 2 node of the sim bridge: the Go2 low-level motor interface in simulation.

The physics engine is the ``engine`` parameter (MuJoCo, the default, or PyBullet): the
node talks to it only through ``backend.SimBackend``, so topics, services and timing
below are the same for both.

Topics:
  publishes  /lowstate (go2_msgs/LowState, every tick), /clock (rosgraph_msgs/Clock),
             /sim/ground_truth (nav_msgs/Odometry, evaluation only), /diagnostics
  subscribes /lowcmd (go2_msgs/LowCmd), /sim/push (geometry_msgs/WrenchStamped:
             continuous push on the base CoM, world frame; a zero wrench ends it)
Services:    /sim/apply_push (go2_msgs/ApplyPush), /sim/set_payload (go2_msgs/SetPayload),
             /sim/set_friction (go2_msgs/SetFriction)

With ``interface: unitree`` it speaks the Go2's own messages instead (unitree_go/LowState on
/lowstate = DDS rt/lowstate, reliable; unitree_go/LowCmd on /lowcmd, read best effort and
CRC-checked, ``crc_rejects``), realtime only and without /clock, as the robot and Unitree's
simulator do: the stack's robot mode (``bringup.py --robot go2``) runs against it.

Timing (docs/architecture.md, Timing): in ``lockstep`` mode the node owns time: it publishes the
LowState of tick k and steps to k + 1 only when the LowCmd with ``tick == k`` has
arrived (or after ``lockstep_timeout_s`` of wall time, reported as a timeout);
in ``realtime`` mode it paces physics to the wall clock and applies the latest
command, counting late commands and overruns; held up for more than
``realtime_max_lag_ticks``, it gives the lost wall time up (``resyncs``, ``lost_ticks``).
"""

from __future__ import annotations

import collections
import time

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from rclpy.duration import Duration
from rclpy.executors import SingleThreadedExecutor
from rosgraph_msgs.msg import Clock

from go2_common import constants as C
from go2_common import conversions as cv
from go2_common import unitree_interface
from go2_common.diagnostics import CounterWatch, diagnostic_array
from go2_common.fast_cdr import decode_lowcmd, encode_ground_truth, encode_lowstate
from go2_common.ros_support import (CONTROL_QOS, ROBOT_READER_QOS, STREAM_QOS, accept_live_changes,
                                    declare_config, run_tick_node)
from go2_common.scenario import parse_scenario
from go2_common.tick_node import TickNode
from go2_common.timing import TimingPolicy
from go2_common.types import GroundTruthData
from go2_common.names import (CLOCK, DIAGNOSTICS, GROUND_TRUTH, LOWCMD, LOWSTATE, SIM_APPLY_PUSH, SIM_PUSH,
                              SIM_SET_FRICTION, SIM_SET_PAYLOAD)
from go2_msgs.msg import LowCmd, LowState
from go2_msgs.srv import ApplyPush, SetFriction, SetPayload
from nav_msgs.msg import Odometry
from sim_bridge_node.backend import create_simulator, scenario_events
from sim_bridge_node.config import BridgeConfig, physics_step_s, simulator_config

#: Exit code of a lockstep run given up because the stack stopped answering.
STALLED_EXIT_CODE = 3

#: Keep at most this many future/unused commands (a misbehaving publisher cannot grow memory).
_MAX_PENDING_COMMANDS = 64


def next_realtime_deadline(previous: float, now: float, period: float, max_lag_ticks: int) -> tuple[float, int]:
    """Realtime pacing: (wall time the next step waits for, ticks of wall time given up).

    The next deadline is one ``period`` after ``previous`` (monotonic seconds).  A step
    that would start more than ``max_lag_ticks`` periods behind it starts now instead and
    the pacing goes on from there: the whole periods skipped are returned.  Catching up
    instead would step back-to-back, faster than any controller answers.
    """
    deadline = previous + period
    behind = now - deadline
    if behind > max_lag_ticks * period:
        return now, int(behind // period)
    return deadline, 0


#: Parameters ``ros2 param set`` may change while the bridge runs: the sensor noise, on or
#: off and its standard deviations (the biases are drawn at the episode's start).
LIVE_PARAMETERS = ("sensor_noise", "joint_pos_noise_std", "joint_vel_noise_std", "gyro_noise_std",
                   "acc_noise_std")


class SimBridgeNode(TickNode):
    """Go2 simulator behind /lowcmd -> /lowstate; ``run()`` is the main loop."""

    def __init__(self, **node_kwargs) -> None:
        super().__init__("sim_bridge", **node_kwargs)
        self.cfg: BridgeConfig = declare_config(self, BridgeConfig(), live=LIVE_PARAMETERS)
        self.rules = TimingPolicy(self.cfg.mode)
        self.scenario = parse_scenario(self.cfg.scenario)
        self.sim = create_simulator(self.cfg.engine, simulator_config(self.cfg))
        self.sim.reset(self.cfg.seed, initial=self.cfg.initial_pose)
        accept_live_changes(self, self.cfg, LIVE_PARAMETERS, self._apply_live_config)
        self._events = scenario_events(self.sim, self.scenario)

        self._unitree = self.cfg.interface == "unitree"
        if self._unitree:
            from unitree_go.msg import LowCmd as RobotLowCmd, LowState as RobotLowState  # noqa: PLC0415
            self._pub_state = self.create_publisher(RobotLowState, LOWSTATE, CONTROL_QOS)
            self._pub_clock = None  # a robot has no /clock: the stack runs on wall time
        else:
            self._pub_state = self.create_publisher(LowState, LOWSTATE, CONTROL_QOS)
            self._pub_clock = self.create_publisher(Clock, CLOCK, CONTROL_QOS)
        self._pub_truth = self.create_publisher(Odometry, GROUND_TRUTH, STREAM_QOS)
        self._pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10)
        # /lowcmd is read raw and decoded with the numpy CDR codec (go2_common.fast_cdr).
        # Realtime: passive, drained at each step's deadline (the bridge sleeps until then
        # instead of being woken by every command: one wake-up per tick instead of two).
        self._sleep_to_deadline = self.rules.paced_by_wall_clock and self.lean_wait
        if self._unitree:
            self.create_decoded_subscription(RobotLowCmd, LOWCMD, self._decode_robot_lowcmd,
                                             self._on_lowcmd, ROBOT_READER_QOS,
                                             wakes=not self._sleep_to_deadline)
        else:
            self.create_decoded_subscription(LowCmd, LOWCMD, decode_lowcmd, self._on_lowcmd, CONTROL_QOS,
                                             wakes=not self._sleep_to_deadline)
        self.create_subscription(WrenchStamped, SIM_PUSH, self._on_push_topic, 10)
        self.create_service(ApplyPush, SIM_APPLY_PUSH, self._on_apply_push)
        self.create_service(SetPayload, SIM_SET_PAYLOAD, self._on_set_payload)
        self.create_service(SetFriction, SIM_SET_FRICTION, self._on_set_friction)

        self._commands: dict[int, object] = {}  # tick -> MotorCommand
        self._latest_command_tick = -1
        self.stats = {"lockstep_timeouts": 0, "late_commands": 0, "overruns": 0, "resyncs": 0,
                      "lost_ticks": 0, "stale_commands_dropped": 0, "duplicate_commands": 0,
                      "crc_rejects": 0}
        #: Ticks whose command was applied, newest last (to tell a repeated answer from a
        #: late one: the LLC answers tick 0 again when a republished tick 0 reaches it).
        self._applied_ticks: collections.deque[int] = collections.deque(maxlen=64)
        self._timeouts_in_a_row = 0
        self._faults = CounterWatch(("rejected_commands", "command_timeouts", "lockstep_timeouts",
                                     "undecodable_commands", "divergences", "crc_rejects"))
        self._late = CounterWatch(("late_commands",), "tick", 0.01)
        self._run_start = time.monotonic()
        self._video = None
        if self.cfg.render_path:
            from sim_bridge_node.video import FollowCameraVideo  # noqa: PLC0415 (needs GL)
            self._video = FollowCameraVideo(self.sim, self.cfg.render_path, self.cfg.render_fps,
                                            self.cfg.render_width, self.cfg.render_height)
        self._viewer = None
        if self.cfg.viewer:
            from sim_bridge_node.viewer import LiveViewer  # noqa: PLC0415 (needs GLFW, a display)
            self._viewer = LiveViewer(self.sim, self.cfg.viewer_fps)
        self.get_logger().info(
            f"{self.cfg.mode} bridge ({self.cfg.engine}): {self.scenario.describe()}, physics dt "
            f"{physics_step_s(self.cfg)} s, "
            f"start pose {self.cfg.initial_pose}, total mass {self.sim.total_mass:.3f} kg")

    def _apply_live_config(self, cfg: BridgeConfig) -> None:
        self.cfg = cfg
        self.sim.config.noise = simulator_config(cfg).noise

    # ------------------------------------------------------------------ inputs

    def _decode_robot_lowcmd(self, raw: bytes):
        """A unitree_go LowCmd (CRC checked).  It carries no tick: it answers the newest
        LowState, i.e. the tick the simulation is at when it arrives."""
        try:
            cmd = unitree_interface.decode_lowcmd(raw)
        except unitree_interface.UnitreeCrcError:
            self.stats["crc_rejects"] += 1
            raise
        cmd.tick = self.sim.tick
        cmd.stamp = self.sim.tick * C.CONTROL_DT
        return cmd

    def _on_lowcmd(self, cmd) -> None:
        if cmd.tick < self.sim.tick:
            if cmd.tick in self._applied_ticks:
                self.stats["duplicate_commands"] += 1  # answered already: harmless
                return
            # In lockstep an answer to an old tick is useless; in realtime it is late.
            self.stats["stale_commands_dropped"] += 1
            return
        if len(self._commands) >= _MAX_PENDING_COMMANDS:
            self._commands.pop(min(self._commands))
        self._commands[cmd.tick] = cmd
        self._latest_command_tick = max(self._latest_command_tick, cmd.tick)

    def _apply_command(self, cmd) -> None:
        ok, reason = self.sim.set_motor_command(cmd)
        if not ok:
            self.get_logger().warn(
                f"rejected /lowcmd for tick {cmd.tick}: {reason} (total rejected: "
                f"{self.sim.rejected_commands}); holding the last valid command",
                throttle_duration_sec=1.0)

    def _on_push_topic(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        wrench = np.array([f.x, f.y, f.z, t.x, t.y, t.z])
        if not np.all(np.isfinite(wrench)):
            self.get_logger().warn("ignored /sim/push with NaN/inf")
            return
        if not wrench.any():
            self.sim.clear_push()
        else:
            self.sim.apply_push(wrench[:3], wrench[3:], None)

    def _on_apply_push(self, request, response):
        try:
            self.sim.apply_push([request.force.x, request.force.y, request.force.z],
                                [request.torque.x, request.torque.y, request.torque.z],
                                request.duration_s if request.duration_s > 0 else None)
            response.success, response.message = True, "push applied"
        except ValueError as exc:
            response.success, response.message = False, str(exc)
        return response

    def _on_set_payload(self, request, response):
        offset = (request.offset.x, request.offset.y, request.offset.z)
        try:
            self.sim.set_payload(request.mass_kg, offset)
            response.success, response.message = True, f"payload {request.mass_kg:g} kg at {offset}"
        except ValueError as exc:
            response.success, response.message = False, str(exc)
        response.total_mass_kg = float(self.sim.total_mass)
        return response

    def _on_set_friction(self, request, response):
        try:
            self.sim.set_friction(request.mu)
            response.success, response.message = True, f"ground friction {request.mu:g}"
        except ValueError as exc:
            response.success, response.message = False, str(exc)
        return response

    # ------------------------------------------------------------------ outputs

    def publish_state(self) -> None:
        state = self.sim.read_state()
        # /lowstate first: the controllers wait for it; /clock and ground truth feed no
        # control loop (the nodes use the stamps in the messages, not their ROS clock).
        if self._unitree:
            self._pub_state.publish(unitree_interface.encode_lowstate(state, round(state.stamp * 1e3)))
        else:
            self._pub_state.publish(encode_lowstate(state))
        if self._pub_clock is not None and state.tick % self.cfg.clock_every == 0:
            self._pub_clock.publish(Clock(clock=cv.seconds_to_time(state.stamp)))
        if state.tick % self.cfg.ground_truth_every == 0:
            pos, quat, lin, ang = self.sim.ground_truth()
            self._pub_truth.publish(encode_ground_truth(GroundTruthData(
                tick=state.tick, stamp=state.stamp, position=pos, quaternion=quat,
                linear_velocity_world=lin, angular_velocity_body=ang)))
        if self._video is not None:
            self._video.maybe_capture()
        if self._viewer is not None:
            self._viewer.maybe_sync()

    def diagnostics(self, wall_elapsed: float) -> dict[str, float | int | str]:
        sim_time = self.sim.tick * C.CONTROL_DT
        position = self.sim.ground_truth()[0]
        return {
            "engine": self.cfg.engine, "tick": self.sim.tick, "sim_time_s": round(sim_time, 6),
            # Where the robot is (world, m): evaluation of a run whose stack has no ground truth.
            "base_x_m": round(float(position[0]), 4), "base_y_m": round(float(position[1]), 4),
            "base_z_m": round(float(position[2]), 4),
            "rtf": round(sim_time / wall_elapsed, 4) if wall_elapsed > 0 else 0.0,
            "rejected_commands": self.sim.rejected_commands,
            "last_rejection": self.sim.last_rejection,
            "command_timeouts": self.sim.command_timeouts, "divergences": self.sim.divergences,
            "damping": int(self.sim.damping_active),
            "undecodable_commands": self.undecodable[LOWCMD], **self.stats,
        }

    def final_report(self) -> dict:
        """What the bridge logs when it is stopped: its diagnostics (the robot's final position
        included)."""
        return self.diagnostics(time.monotonic() - self._run_start)

    def _publish_diagnostics(self, wall_elapsed: float) -> None:
        values = self.diagnostics(wall_elapsed)
        # WARN while commands are rejected, time out or (realtime) come late for > 1 % of ticks.
        level, why = max(self._faults.check(values), self._late.check(values), key=lambda status: status[0])
        msg = diagnostic_array("sim_bridge", f"{self.cfg.mode} tick {self.sim.tick}"
                               + ("" if why == "ok" else f": {why}"), values, level)
        msg.header.stamp = cv.seconds_to_time(self.sim.tick * C.CONTROL_DT)
        self._pub_diag.publish(msg)

    # ------------------------------------------------------------------ main loop

    def _step(self) -> None:
        for event in self._events.pop(self.sim.tick, ()):
            event()
        self.sim.step_tick()
        self.publish_state()

    def _done(self) -> bool:
        return self.cfg.duration_s > 0 and self.sim.tick * C.CONTROL_DT >= self.cfg.duration_s - 1e-9

    def run(self, executor: SingleThreadedExecutor) -> None:
        """Run until shutdown or ``duration_s``; lockstep or realtime per ``mode``."""
        start = self._run_start = time.monotonic()
        last_diag = start
        self.publish_state()
        if self.rules.waits_for_inputs:
            self._wait_for_first_command(executor)
            start = time.monotonic()
        next_deadline = start
        while self.running() and not self._done():
            if self.rules.waits_for_inputs:
                self._lockstep_wait(executor)
                cmd = self._commands.pop(self.sim.tick, None)
            else:
                next_deadline = self._next_deadline(next_deadline)
                self._realtime_wait(executor, next_deadline)
                cmd = self._take_latest_command()
            if cmd is not None:
                self._apply_command(cmd)
                self._applied_ticks.append(cmd.tick)
            self._step()
            self.spin_others(executor)
            now = time.monotonic()
            if now - last_diag >= 1.0:
                self._publish_diagnostics(now - start)
                last_diag = now
        self._publish_diagnostics(time.monotonic() - start)
        # The final counts: bringup's summary reads them, so they must reach it before this
        # process (and its DDS writer) goes (at most 1 s; at once when nobody listens).
        self._pub_diag.wait_for_all_acked(Duration(seconds=1.0))
        if self._video is not None:
            self._video.close()
        if self._viewer is not None:
            self.get_logger().info(f"viewer: {self._viewer.frames} frames"
                                   + (" (window closed by the user)" if self._viewer.closed_by_user else ""))
            self._viewer.close()
        self.get_logger().info(f"bridge stopped: {self.diagnostics(time.monotonic() - start)}")

    def destroy_node(self) -> None:
        self.sim.close()  # the engine's resources (PyBullet: its physics connection)
        super().destroy_node()

    def _wait_for_first_command(self, executor) -> None:
        """Republish tick 0 until a controller answers (discovery can take a while)."""
        waited_since = time.monotonic()
        last_publish = waited_since
        last_log = waited_since
        while self.running() and 0 not in self._commands:
            self.spin_ticks(0.05, executor)
            self.spin_others(executor)
            now = time.monotonic()
            if now - last_publish >= self.cfg.startup_republish_s:
                self.publish_state()
                last_publish = now
            if now - last_log >= 5.0:
                self.get_logger().info(f"waiting for the first LowCmd on {self.resolve_topic_name(LOWCMD)} "
                                       f"({now - waited_since:.0f} s)")
                last_log = now

    def _lockstep_wait(self, executor) -> None:
        tick = self.sim.tick
        deadline = time.monotonic() + self.cfg.lockstep_timeout_s
        while tick not in self._commands and self.running():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                self.stats["lockstep_timeouts"] += 1
                self._timeouts_in_a_row += 1
                self.get_logger().warn(
                    f"no LowCmd for tick {tick} within {self.cfg.lockstep_timeout_s} s; stepping "
                    f"with the held command (timeouts: {self.stats['lockstep_timeouts']})",
                    throttle_duration_sec=1.0)
                limit = self.cfg.lockstep_max_consecutive_timeouts
                if limit and self._timeouts_in_a_row >= limit:
                    self.get_logger().error(
                        f"{self._timeouts_in_a_row} ticks in a row without their /lowcmd: the stack "
                        f"stopped answering (a node hung or exited); stopping the simulation")
                    raise SystemExit(STALLED_EXIT_CODE)
                return
            self.spin_ticks(min(remaining, 0.1), executor)
        self._timeouts_in_a_row = 0

    def _next_deadline(self, previous: float) -> float:
        """Realtime: the deadline of the next step; counts overruns (a step that starts a
        period or more behind the wall clock) and resyncs (``next_realtime_deadline``)."""
        period = C.CONTROL_DT / self.cfg.realtime_factor
        now = time.monotonic()
        deadline, lost = next_realtime_deadline(previous, now, period, self.cfg.realtime_max_lag_ticks)
        behind = now - (previous + period)  # after the step's own deadline, s
        if behind > period:
            self.stats["overruns"] += 1
        if lost:
            self.stats["resyncs"] += 1
            self.stats["lost_ticks"] += lost
            self.get_logger().warn(
                f"tick {self.sim.tick}: {1e3 * behind:.1f} ms behind the wall clock; "
                f"gave up {lost} ticks of wall time and pacing goes on from now (resyncs: "
                f"{self.stats['resyncs']}, ticks lost: {self.stats['lost_ticks']})", throttle_duration_sec=1.0)
        return deadline

    def _realtime_wait(self, executor, deadline: float) -> None:
        if self._sleep_to_deadline:
            remaining = deadline - time.monotonic()
            if remaining > 0:
                time.sleep(remaining)
            self.drain_ticks()
            return
        while time.monotonic() < deadline:
            self.spin_ticks(max(0.0, deadline - time.monotonic()), executor)

    def _take_latest_command(self):
        """Realtime: the newest command; its absence for the current tick is a deadline miss."""
        if 0 <= self._latest_command_tick < self.sim.tick:
            self.stats["late_commands"] += 1  # the LLC did not answer this tick in time
        if not self._commands:
            return None
        latest = self._commands[max(self._commands)]
        self._commands.clear()
        return latest


def main(args=None) -> None:
    run_tick_node(SimBridgeNode, args)


if __name__ == "__main__":
    main()
