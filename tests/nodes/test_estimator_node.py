"""state_estimator_node with the real bridge over DDS: stand up, hold, damp on a stale MPC.

The bridge and the estimator/LLC run as their own processes.  The test plays
the MPC's part on /ccmpc/output (the input under test: the LLC must go to
damping once it stops): for every /lowstate tick it publishes an output that
asks for the default standing pose, until it falls silent.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from go2_common import constants as C  # noqa: E402
from go2_common import conversions as cv  # noqa: E402
from go2_common.fast_cdr import decode_lowstate  # noqa: E402
from go2_common.ros_support import CONTROL_QOS, STATUS_LOG_QOS, STREAM_QOS  # noqa: E402
from go2_common.tick_node import TickNode  # noqa: E402
from go2_common.types import MpcOutputData  # noqa: E402
from go2_msgs.msg import EstimatedState, LowState, MpcOutput  # noqa: E402

from harness import NodeProcess, set_parameters, spin_until  # noqa: E402

pytestmark = pytest.mark.dds


class MpcStandIn(TickNode):
    def __init__(self, silent_after_s: float, deaf_for_wall_s: float = 0.0):
        super().__init__("mpc_stand_in")
        self.silent_after_s = silent_after_s
        #: Ignore /lowstate for this long (wall) after the first one: an MPC still loading.
        self.deaf_for_wall_s = deaf_for_wall_s
        self._first_state_wall = None
        self.diagnostics: dict[str, str] = {}
        self.statuses: list[tuple[float, str]] = []
        self.truth = []
        self.estimates = {}
        self.sim_time = 0.0
        self._pub = self.create_publisher(MpcOutput, "/ccmpc/output", CONTROL_QOS)
        self.create_tick_subscription(LowState, "/lowstate", self._on_state, CONTROL_QOS, raw=True)
        self.create_tick_subscription(Odometry, "/sim/ground_truth", self._on_truth, STREAM_QOS)
        self.create_tick_subscription(EstimatedState, "/state_estimate", self._on_estimate, CONTROL_QOS)
        self.create_subscription(String, "/controller/status", self._on_status, STATUS_LOG_QOS)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diagnostics, 10)

    def _on_state(self, raw):
        state = decode_lowstate(raw)
        self.sim_time = state.stamp
        if self._first_state_wall is None:
            self._first_state_wall = time.monotonic()
        if time.monotonic() - self._first_state_wall < self.deaf_for_wall_s:
            return
        if state.stamp >= self.silent_after_s:
            return
        self._pub.publish(cv.mpc_output_to_msg(MpcOutputData(
            tick=state.tick, stamp=state.stamp, tau_ff=np.zeros(12),
            q_ref=C.DEFAULT_JOINT_POSITIONS.copy(), dq_ref=np.zeros(12), contact=np.ones(4),
            phase_time_left=np.full(4, 0.2))))

    def _on_truth(self, msg):
        truth = cv.odometry_to_ground_truth(msg)
        if not self.truth or truth.stamp > self.truth[-1].stamp:
            self.truth.append(truth)

    def _on_estimate(self, msg):
        self.estimates[round(cv.time_to_seconds(msg.header.stamp), 6)] = cv.estimated_state_from_msg(msg)

    def _on_status(self, msg):
        self.statuses.append((self.sim_time, msg.data))

    def _on_diagnostics(self, msg):
        for status in msg.status:
            if status.name == "state_estimator":
                self.diagnostics = {kv.key: kv.value for kv in status.values}
                self.diagnostics_status = (status.level, status.message)


def test_stand_up_hold_then_damping_on_stale_mpc(tmp_path):
    rclpy.init()
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node",
                         {"initial_pose": "lying", "lockstep_timeout_s": 5.0}, tmp_path / "bridge.log")
    llc = NodeProcess("state_estimator_node", "state_estimator_node",
                      {"llc.controller": "mpc_pd", "input_timeout_s": 0.05},
                      tmp_path / "estimator.log")
    mpc = MpcStandIn(silent_after_s=8.0)
    executor = SingleThreadedExecutor()
    executor.add_node(mpc)
    try:
        done = spin_until(mpc, lambda: any(s.startswith("DAMPING") for _, s in mpc.statuses),
                          timeout=150.0, executor=executor)
        assert done, (f"statuses {mpc.statuses}\nestimator log:\n{llc.log()[-3000:]}\n"
                      f"bridge log:\n{bridge.log()[-2000:]}")
        # /diagnostics says so: ERROR while the safety stop damps the motors.
        assert spin_until(mpc, lambda: getattr(mpc, "diagnostics_status", (None,))[0] == DiagnosticStatus.ERROR,
                          timeout=10.0, executor=executor), getattr(mpc, "diagnostics_status", None)
        assert "safety stop" in mpc.diagnostics_status[1]
    finally:
        llc.stop()
        bridge.stop()
        mpc.destroy_node()
        rclpy.shutdown()

    states = [s.split(":")[0] for _, s in mpc.statuses]
    assert states.index("STAND_UP") < states.index("HOLD") < states.index("LOCOMOTION") \
        < states.index("DAMPING"), mpc.statuses
    t_loco = next(t for t, s in mpc.statuses if s.startswith("LOCOMOTION"))
    t_damp, damp_reason = next((t, s) for t, s in mpc.statuses if s.startswith("DAMPING"))
    assert "stale" in damp_reason.lower() or "mpc" in damp_reason.lower(), damp_reason
    assert t_damp >= 8.0, "damped before the MPC output went stale"

    # Standing: from lying (base ~0.12 m) up to the default pose (~0.32 m, kp 28 sags a bit),
    # then held for 5 s within 1 cm.
    heights = {round(t.stamp, 6): t.position[2] for t in mpc.truth}
    hold = np.array([h for s, h in heights.items() if t_loco + 0.5 <= s <= t_loco + 5.5])
    assert hold.size > 2000
    assert 0.26 < hold.mean() < 0.34 and np.ptp(hold) < 0.01, (hold.mean(), np.ptp(hold))

    # Estimator against ground truth while standing still: velocity and height.
    est_err, h_err = [], []
    for t in mpc.truth:
        est = mpc.estimates.get(round(t.stamp, 6))
        if est is not None and t_loco + 0.5 <= t.stamp <= t_loco + 5.5:
            est_err.append(np.linalg.norm(est.linear_velocity_world - t.linear_velocity_world))
            h_err.append(abs(est.position[2] - t.position[2]))
    assert len(est_err) > 2000
    assert np.sqrt(np.mean(np.square(est_err))) < 0.05
    assert max(h_err) < 0.01


def test_lockstep_start_waits_for_a_late_mpc_instead_of_stalling(tmp_path, first_tick_timeout_s=None):
    """An MPC that answers only 4 s (wall) after the first /lowstate -- a node still
    loading -- must delay the start, not make the LLC go on without it: with a 0.25 s
    input timeout that would time out at tick 0 and then on every later tick the MPC
    has not answered (the start-up stall seen on a loaded machine), about 16 times.

    The input timeout is 0.25 s rather than the default 0.05 s: the stand-in MPC runs
    in this test process, and on a loaded CI machine it has missed 0.05 s a few times
    in 577 ticks long after the start, which is not what this test is about."""
    rclpy.init()
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node", {"lockstep_timeout_s": 30.0},
                         tmp_path / "bridge.log")
    llc_params = {"llc.controller": "mpc_pd", "input_timeout_s": 0.25}
    if first_tick_timeout_s is not None:
        llc_params["first_tick_timeout_s"] = first_tick_timeout_s
    llc = NodeProcess("state_estimator_node", "state_estimator_node", llc_params,
                      tmp_path / "estimator.log")
    mpc = MpcStandIn(silent_after_s=1e9, deaf_for_wall_s=4.0)
    executor = SingleThreadedExecutor()
    executor.add_node(mpc)
    try:
        started = spin_until(mpc, lambda: int(mpc.diagnostics.get("ticks", "0")) > 500,
                             timeout=120.0, executor=executor)
        assert started, f"estimator log:\n{llc.log()[-3000:]}"
    finally:
        llc.stop()
        bridge.stop()
        mpc.destroy_node()
        rclpy.shutdown()
    log = llc.log()
    assert "tick 0: inputs not there" not in log, log[-2000:]
    # Zero expected; at most one 0.25 s hiccup of the in-process stand-in is tolerated.
    assert int(mpc.diagnostics["input_timeouts"]) <= 1, (mpc.diagnostics, log[-2000:])


def test_live_llc_gains_reach_the_motors_and_unsafe_ones_are_refused(tmp_path):
    """``ros2 param set /state_estimator llc.kp 40`` while walking: the LowCmds carry kp 40
    from then on; a kp beyond its range (60) and a structural parameter are refused, and
    the gains stay."""
    from go2_msgs.msg import LowCmd

    rclpy.init()
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node", {"initial_pose": "lying", "lockstep_timeout_s": 5.0},
                         tmp_path / "bridge.log")
    llc = NodeProcess("state_estimator_node", "state_estimator_node", {"llc.controller": "mpc_pd"},
                      tmp_path / "estimator.log")
    mpc = MpcStandIn(silent_after_s=1e9)
    gains: list[tuple[float, float, float]] = []  # (stamp, kp, kd) of each LowCmd
    mpc.create_tick_subscription(LowCmd, "/lowcmd", lambda m: gains.append(
        (cv.time_to_seconds(m.header.stamp), m.motor_cmd[0].kp, m.motor_cmd[0].kd)), CONTROL_QOS, wakes=False)
    executor = SingleThreadedExecutor()
    executor.add_node(mpc)
    try:
        assert spin_until(mpc, lambda: any(s.startswith("LOCOMOTION") for _, s in mpc.statuses), 150.0, executor), \
            llc.log()[-3000:]
        assert spin_until(mpc, lambda: gains and gains[-1][1:] == (28.0, 1.0), 30.0, executor), gains[-3:]
        results = set_parameters(mpc, executor, "/state_estimator", llc__kp=40.0, llc__kd=2.0)
        assert all(r.successful for r in results), [r.reason for r in results]
        assert spin_until(mpc, lambda: gains[-1][1:] == (40.0, 2.0), 30.0, executor), gains[-3:]
        (too_stiff,) = set_parameters(mpc, executor, "/state_estimator", llc__kp=100.0)
        assert not too_stiff.successful and "out of range" in too_stiff.reason.lower(), too_stiff.reason
        (frozen,) = set_parameters(mpc, executor, "/state_estimator", llc__controller="ours")
        assert not frozen.successful and "read-only" in frozen.reason, frozen.reason
        n = len(gains)
        assert spin_until(mpc, lambda: len(gains) > n + 50, 30.0, executor)
        assert {g[1:] for g in gains[n:]} == {(40.0, 2.0)}
    finally:
        llc.stop()
        bridge.stop()
        mpc.destroy_node()
        rclpy.shutdown()
    assert "live parameter change: llc.kp=40.0" in llc.log()
