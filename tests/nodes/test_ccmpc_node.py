"""ccmpc_node over real DDS: one output per tick, forces that carry the robot, bad input survived.

The test feeds the node what the estimator would send for a robot standing still
at the default pose (the EstimatedState of each tick, with its measured joint
angles), then garbage, and reads /ccmpc/output.
"""

from __future__ import annotations

import contextlib
import math
import os
import re
import signal
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from geometry_msgs.msg import Twist  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import deserialize_message  # noqa: E402

from go2_common import constants as C  # noqa: E402
from go2_common import conversions as cv  # noqa: E402
from go2_common import leg_kinematics as lk  # noqa: E402
from go2_common.fast_cdr import encode_estimated_state, read_mpc_output_status  # noqa: E402
from go2_common.ros_support import COMMAND_QOS, CONTROL_QOS  # noqa: E402
from go2_common.tick_node import TickNode  # noqa: E402
from go2_common.types import (MPC_STATUS_FALLBACK_PREVIOUS, MPC_STATUS_FALLBACK_STATIC,  # noqa: E402
                              MPC_STATUS_SOLVED, MPC_STATUS_SOLVED_INACCURATE,
                              EstimatedStateData)
from go2_msgs.msg import EstimatedState, MpcOutput  # noqa: E402

from harness import NodeProcess, set_parameters, spin_until  # noqa: E402

pytestmark = pytest.mark.dds

TOTAL_MASS = 15.206408  # kg, sum of the MJCF body masses
HEIGHT = 0.30  # m, the MPC's desired height (CcmpcConfig.mpc.desired_height)


def _estimate(tick: int, nan: bool = False, locomotion_since: float = math.nan) -> EstimatedStateData:
    """A robot standing still at HEIGHT with the feet under the hips (on the ground)."""
    stamp = tick * C.CONTROL_DT
    feet_base = lk.foot_positions_base(C.DEFAULT_JOINT_POSITIONS).copy()
    feet_base[:, 2] = -HEIGHT + C.FOOT_RADIUS
    q = lk.inverse_kinematics(feet_base, clamp=True)
    position = np.array([0.0, 0.0, np.nan if nan else HEIGHT])
    est = EstimatedStateData(tick=tick, stamp=stamp, position=position,
                             quaternion=np.array([1.0, 0, 0, 0]), rpy=np.zeros(3),
                             linear_velocity_world=np.zeros(3), linear_velocity_body=np.zeros(3),
                             angular_velocity_body=np.zeros(3), angular_velocity_world=np.zeros(3),
                             foot_positions_world=feet_base + position,
                             contact_probability=np.ones(4), covariance_diagonal=np.full(18, 1e-4),
                             joint_positions=q, locomotion_since=locomotion_since)
    return est


class MpcClient(TickNode):
    def __init__(self):
        super().__init__("ccmpc_test_client")
        self.outputs: dict[int, MpcOutput] = {}
        self._est = self.create_publisher(EstimatedState, "/state_estimate", CONTROL_QOS)
        self._cmd = self.create_publisher(Twist, "/cmd_vel", COMMAND_QOS)
        self.create_tick_subscription(MpcOutput, "/ccmpc/output", self._on_output, CONTROL_QOS,
                                      raw=True)
        self.status_reads = []

    def _on_output(self, raw):
        msg = deserialize_message(raw, MpcOutput)
        self.outputs[msg.tick] = msg
        self.status_reads.append((read_mpc_output_status(raw),
                                  (msg.tick, msg.solve_time_ms, msg.iterations, msg.status,
                                   msg.command_clamped)))

    def publish_raw(self, estimate: bytes) -> None:
        self._est.publish(estimate)

    def send(self, tick: int, nan: bool = False, locomotion_since: float = math.nan) -> None:
        self._est.publish(cv.estimated_state_to_msg(_estimate(tick, nan, locomotion_since)))

    def command(self, vx: float, vy: float, wz: float) -> None:
        msg = Twist()
        msg.linear.x, msg.linear.y, msg.angular.z = vx, vy, wz
        self._cmd.publish(msg)


@contextlib.contextmanager
def _mpc_node(tmp_path, params: dict):
    """The ccmpc node (own process) and a client that has had the output of tick 0."""
    rclpy.init()
    node = NodeProcess("ccmpc_node", "ccmpc_node", params, tmp_path / "ccmpc.log")
    client = MpcClient()
    executor = SingleThreadedExecutor()
    executor.add_node(client)
    try:
        # Discovery: resend tick 0 until the first output comes back.
        assert spin_until(client, lambda: (client.send(0) or True) and 0 in client.outputs, 30.0,
                          executor), node.log()[-3000:]
        yield node, client, executor
    finally:
        node.stop()
        client.destroy_node()
        rclpy.shutdown()


def test_outputs_per_tick_forces_and_bad_input(tmp_path):
    with _mpc_node(tmp_path, {"command_ramp.enabled": True}) as (node, client, executor):
        # The estimate of the tick solved last, again (the estimator resends tick 0 at
        # start-up): answered again with the same output, not solved a second time.
        def answers_to_0():
            return [full for _, full in client.status_reads if full[0] == 0]
        before = len(answers_to_0())
        client.send(0)
        assert spin_until(client, lambda: len(answers_to_0()) > before, 10.0, executor), node.log()[-2000:]
        assert len(set(answers_to_0())) == 1, answers_to_0()  # same solve time, iterations, status
        for tick in range(1, 200):
            client.send(tick)
            assert spin_until(client, lambda: tick in client.outputs, 10.0, executor), node.log()[-2000:]
        # Garbage: a NaN estimate must give a fallback output, not a crash.
        for tick in range(200, 210):
            client.send(tick, nan=True)
            assert spin_until(client, lambda: tick in client.outputs, 10.0, executor), node.log()[-2000:]
        # A command outside the grid is clamped and flagged -- once the command ramp
        # (go2_common.heading.CommandRamp, 1 m/s^2 from zero at the start of locomotion,
        # which the estimates carry from tick 260 on) passes the grid's vx 1.0 m/s:
        # 1.0 s = 500 ticks after it, by hand.  Each output carries the ramped command.
        start_tick = 260
        client.command(3.0, 0.0, 0.0)
        time.sleep(1.0)  # the node reads /cmd_vel between ticks, ~10 Hz wall
        tick, deadline = 209, time.monotonic() + 60.0
        while not client.outputs[tick].command_clamped:
            assert time.monotonic() < deadline, "the clamped command never reached the outputs"
            tick += 1
            client.send(tick, locomotion_since=start_tick * C.CONTROL_DT if tick >= start_tick else math.nan)
            assert spin_until(client, lambda: tick in client.outputs, 10.0, executor)
        # vx = 500 x 0.002 m/s = 1.0 at tick 760: the first tick above it is 760 or 761,
        # as the sum of 500 steps of 0.002 rounds.
        assert 500 <= tick - start_tick <= 501, tick
        for t in (250, start_tick, start_tick + 100, start_tick + 250, tick):
            vx = max(t - start_tick, 0) * C.CONTROL_DT * 1.0
            np.testing.assert_allclose(client.outputs[t].command, [vx, 0.0, 0.0], atol=1e-9, err_msg=str(t))
        last_tick = tick
        assert node.proc.poll() is None, node.log()[-2000:]

    # The monitor's partial read of the raw message agrees with the full decoding.
    for fast, full in client.status_reads:
        assert fast == full, (fast, full)
    good = [client.outputs[t] for t in range(50, 200)]
    assert all(o.status in (MPC_STATUS_SOLVED, MPC_STATUS_SOLVED_INACCURATE) for o in good)
    # Standing still (trotting in place at zero command): over a gait cycle the stance
    # forces carry the weight, m g = 149.2 N; each output's vertical forces are >= 0.
    fz = np.array([np.array(o.grf).reshape(4, 3)[:, 2] for o in good])
    assert (fz >= -1e-6).all()
    assert fz.sum(axis=1).mean() == pytest.approx(TOTAL_MASS * 9.81, rel=0.1)
    # Swing legs carry no force and no feed-forward torque.
    for o in good:
        grf, contact = np.array(o.grf).reshape(4, 3), np.array(o.contact)
        assert np.all(grf[contact < 0.5] == 0.0)
        assert np.all(np.array(o.tau_ff).reshape(4, 3)[contact < 0.5] == 0.0)
    bad = [client.outputs[t] for t in range(200, 210)]
    assert all(o.status in (MPC_STATUS_FALLBACK_STATIC, MPC_STATUS_FALLBACK_PREVIOUS) for o in bad)
    assert all(np.all(np.isfinite(o.tau_ff)) for o in bad)
    assert client.outputs[last_tick].command_clamped and not client.outputs[150].command_clamped


def test_realtime_skips_a_backlog_to_the_newest_tick(tmp_path):
    """40 ticks arrive faster than the MPC can solve them (~1 ms each): in realtime mode it
    must solve the newest tick waiting, not work through the queue in order -- which is
    what it did before, falling further behind each tick on a loaded machine."""
    burst = range(1, 41)
    with _mpc_node(tmp_path, {"mode": "realtime"}) as (node, client, executor):
        # The node is stopped (SIGSTOP) while the 40 go out, so they are all waiting when it
        # resumes.  (Sent to a running node, DDS delivered them about as fast as it solved
        # them, on a quiet machine as on a loaded one, and it skipped nothing.)
        raw = [encode_estimated_state(_estimate(tick)) for tick in burst]
        os.kill(node.proc.pid, signal.SIGSTOP)
        try:
            for message in raw:
                client.publish_raw(message)
            time.sleep(0.3)  # the writer sends them into the stopped reader's socket buffer
        finally:
            os.kill(node.proc.pid, signal.SIGCONT)
        assert spin_until(client, lambda: burst[-1] in client.outputs, 10.0, executor), node.log()[-2000:]
    # Which ticks the client sees says little (its own queue keeps the last 20 outputs); the
    # node's count does.
    skipped = re.search(r"'skipped_ticks': (\d+)", node.log())
    assert skipped and int(skipped.group(1)) > 0, node.log()[-1000:]


def _set_parameters(client, executor, **values):
    """Set parameters of /ccmpc as `ros2 param set` does (its parameter services); the results."""
    return set_parameters(client, executor, "/ccmpc", **values)


def test_live_parameters_change_the_running_mpc_and_bad_ones_are_refused(tmp_path):
    """``chance.*`` change the tightening while the node runs: a confidence of 1 - 1e-7 with a
    cap of 400 N asks for margins the friction pyramids cannot give, and the forces no longer
    carry the weight (measured: 36 N of the 149 N); with the chance constraints turned off
    they carry it again.  A structural parameter and an out-of-range value are refused with
    the reason."""
    with _mpc_node(tmp_path, {}) as (node, client, executor):
        tick = [0]

        def run(n: int = 100) -> tuple[float, float]:
            """(mean vertical force sum, N; share of solved outputs) over the next n ticks."""
            sums, solved = [], 0
            for _ in range(n):
                tick[0] += 1
                client.send(tick[0])
                assert spin_until(client, lambda: tick[0] in client.outputs, 10.0, executor), node.log()[-2000:]
                out = client.outputs[tick[0]]
                sums.append(np.array(out.grf).reshape(4, 3)[:, 2].sum())
                solved += out.status in (MPC_STATUS_SOLVED, MPC_STATUS_SOLVED_INACCURATE)
            return float(np.mean(sums)), solved / n

        weight = TOTAL_MASS * 9.81
        fz, solved = run()
        assert fz == pytest.approx(weight, rel=0.1) and solved == 1.0
        results = _set_parameters(client, executor, chance__alpha=0.9999999, chance__max_tightening=400.0)
        assert all(r.successful for r in results), [r.reason for r in results]
        run(20)  # the change is taken between ticks, at the node's ~10 Hz parameter service
        fz, solved = run()
        assert fz < 0.5 * weight, (fz, solved)
        results = _set_parameters(client, executor, chance__chance_constrained=False)
        assert results[0].successful
        run(100)  # the change, and the warm start and the force history recovering
        fz, solved = run(200)
        assert fz > 0.8 * weight and solved == 1.0, (fz, solved)  # measured: 134 N, rising
        refused = _set_parameters(client, executor, mpc__horizon=12)
        assert not refused[0].successful and "read-only parameter: mpc.horizon" in refused[0].reason
        refused = _set_parameters(client, executor, chance__alpha=1.5)
        assert not refused[0].successful and "chance.alpha must be in (0, 1)" in refused[0].reason
        assert "live parameter change: chance.alpha=0.9999999" in node.log()
