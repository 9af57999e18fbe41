"""sim_bridge_node over real DDS: the bridge runs as its own process; this test answers it.

Checks lockstep behaviour (waits for the tick's command, deterministic), the
stand hold through the ROS interface, rejection of garbage commands, the
command timeout -> damping, and the push / payload services; the lockstep contract
(one /lowstate per tick, the command of tick k over the step k -> k + 1, a damped fall
once the commands stop) for every physics engine.
"""

from __future__ import annotations

import multiprocessing
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import Vector3  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from go2_common import constants as C  # noqa: E402
from go2_common import conversions as cv  # noqa: E402
from go2_common.fast_cdr import decode_lowstate, encode_lowcmd  # noqa: E402
from go2_common.ros_support import CONTROL_QOS, STREAM_QOS  # noqa: E402
from go2_common.tick_node import TickNode  # noqa: E402
from go2_common.types import MotorCommand  # noqa: E402
from go2_msgs.msg import LowCmd, LowState  # noqa: E402
from go2_msgs.srv import ApplyPush, SetPayload  # noqa: E402
from sim_bridge_node.engines import ENGINES  # noqa: E402

from harness import NodeProcess, set_parameters, spin_until  # noqa: E402

pytestmark = pytest.mark.dds

TOTAL_MASS = 15.206408  # kg, sum of the MJCF body masses (tests/unit/go2_common/test_model.py)


def stand_command() -> MotorCommand:
    return MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5)


class BridgeClient(TickNode):
    """Answers /lowstate tick k with ``policy(state)``: a MotorCommand, raw bytes, a list of
    those, or None (no answer); records everything."""

    def __init__(self, policy):
        super().__init__("bridge_test_client")
        self.policy = policy
        self.states, self.truth, self.diagnostics = [], [], {}
        self._pub = self.create_publisher(LowCmd, "/lowcmd", CONTROL_QOS)
        self.create_tick_subscription(LowState, "/lowstate", self._on_state, CONTROL_QOS, raw=True)
        self.create_tick_subscription(Odometry, "/sim/ground_truth", self._on_truth, STREAM_QOS)
        self.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, 10)

    def _on_state(self, raw):
        state = decode_lowstate(raw)
        if self.states and state.tick == self.states[-1].tick:
            return  # tick 0 is republished until the first answer
        self.states.append(state)
        answer = self.policy(state)
        for item in answer if isinstance(answer, list) else [answer]:
            if isinstance(item, bytes):
                self._pub.publish(item)  # raw bytes, as they are
            elif item is not None:
                item.tick, item.stamp = state.tick, state.stamp
                self._pub.publish(encode_lowcmd(item))

    def _on_truth(self, msg):
        truth = cv.odometry_to_ground_truth(msg)
        if self.truth and truth.stamp <= self.truth[-1].stamp:
            return  # tick 0 is republished until the first answer
        self.truth.append(truth)

    def _on_diag(self, msg):
        for status in msg.status:
            if status.name == "sim_bridge":
                self.diagnostics = {kv.key: kv.value for kv in status.values}


@pytest.fixture
def ros_context():
    rclpy.init()
    yield
    rclpy.shutdown()


def _run(tmp_path, policy, params, until, timeout=60.0, name="bridge"):
    """Start the bridge with ``params``, answer with ``policy`` until ``until(client)``."""
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node", params, tmp_path / f"{name}.log")
    client = BridgeClient(policy)
    executor = SingleThreadedExecutor()
    executor.add_node(client)
    try:
        reached = spin_until(client, lambda: until(client), timeout, executor)
    finally:
        bridge.stop()
        client.destroy_node()
    assert reached, f"condition not reached; bridge log:\n{bridge.log()[-3000:]}"
    return client, bridge


def test_lockstep_waits_for_the_command_of_each_tick(tmp_path, ros_context):
    # Nobody answers: for 3 s (discovery included) the bridge only republishes tick 0.
    deadline = time.monotonic() + 3.0
    client, _ = _run(tmp_path, lambda s: None, {"initial_pose": "standing"},
                     until=lambda c: time.monotonic() > deadline and bool(c.states), timeout=10.0)
    assert [s.tick for s in client.states] == [0]


def _tick_code(tick: int) -> float:
    """A feed-forward torque that tells tick k from k - 1 and k + 1 (N m, in [-0.5, 0.48])."""
    return 0.02 * (tick % 50 - 25)


@pytest.mark.parametrize("engine", ENGINES)
def test_the_lockstep_contract_holds_for_every_engine(engine, tmp_path, ros_context):
    """Standing, every tick k answered: up to ``last`` the FR hip gets kp = kd = 0 and the
    feed-forward ``_tick_code(k)`` (the other motors hold the pose), so LowState k + 1's
    tau_est[0] is that torque exactly (float32 both ways) if and only if the command of tick k
    drove the step k -> k + 1.  From ``last`` on every answer is invalid (NaN), so the last
    valid command goes stale: the bridge holds it until command_timeout_s (0.1 s) has passed
    since it came, i.e. over the steps of ticks last .. last + 48, then damps (kp 0, tau 0),
    and the robot folds to the ground."""
    last, end = 400, 1500

    def policy(state):
        cmd = stand_command()
        cmd.kp[0] = cmd.kd[0] = 0.0
        cmd.tau[0] = _tick_code(state.tick) if state.tick < last else np.nan
        return cmd

    params = {"engine": engine, "initial_pose": "standing", "duration_s": end * C.CONTROL_DT,
              "command_timeout_s": 0.1}
    client, bridge = _run(tmp_path, policy, params, timeout=180.0, name=engine,
                          until=lambda c: bool(c.states) and c.states[-1].tick >= end and bool(c.truth)
                          and c.truth[-1].stamp >= end * C.CONTROL_DT - 1e-9 and c.diagnostics.get("tick") == str(end))
    assert f"lockstep bridge ({engine})" in bridge.log()
    diag = client.diagnostics
    assert diag["engine"] == engine
    # One /lowstate per tick, none skipped or repeated (the test keeps the first tick 0),
    # and no tick stepped without its answer.
    assert [s.tick for s in client.states] == list(range(end + 1))
    assert diag["lockstep_timeouts"] == "0" and int(diag["rejected_commands"]) == end - last
    held = np.float32(_tick_code(last - 1))
    for k in range(end):
        applied = client.states[k + 1].tau_est[0]
        if k < last:
            assert applied == np.float32(_tick_code(k)), (k, applied)
        elif k < last + 49:
            assert applied == held, (k, applied)  # the last valid command, held until the timeout
    assert client.states[last + 50].tau_est[0] != held  # damping from the step of tick last + 49
    assert diag["command_timeouts"] == "1" and diag["damping"] == "1"
    heights = {round(t.stamp / C.CONTROL_DT): t.position[2] for t in client.truth}
    assert heights[last] > 0.3  # standing while commanded
    assert heights[end] < 0.2, heights[end]  # folded, damped, on the ground


def test_a_repeated_answer_is_a_duplicate_not_a_stale_command(tmp_path, ros_context):
    # Every tick answered twice (as the LLC answers a republished tick 0 again): the
    # second copy often arrives after the bridge stepped.  That must not count as a
    # stale command, which the experiment runner takes for a disturbed run.
    client, _ = _run(tmp_path, lambda s: [stand_command(), stand_command()],
                     {"initial_pose": "standing"},
                     until=lambda c: int(c.diagnostics.get("tick", 0)) > 1000, timeout=60.0)
    diag = client.diagnostics
    assert diag["stale_commands_dropped"] == "0", diag
    assert int(diag["duplicate_commands"]) > 0, diag


def test_lockstep_gives_up_when_the_stack_stops_answering(tmp_path, ros_context):
    # Answer ticks 0..49, then fall silent: after 5 timeouts of 0.2 s in a row the bridge
    # must exit with code 3 (not crawl on at one tick per timeout).
    params = {"initial_pose": "standing", "lockstep_timeout_s": 0.2,
              "lockstep_max_consecutive_timeouts": 5}
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node", params, tmp_path / "bridge.log")
    client = BridgeClient(lambda s: stand_command() if s.tick < 50 else None)
    executor = SingleThreadedExecutor()
    executor.add_node(client)
    try:
        assert spin_until(client, lambda: bridge.proc.poll() is not None, 30.0, executor), \
            bridge.log()[-2000:]
    finally:
        code = bridge.stop()
        client.destroy_node()
    assert code == 3, bridge.log()[-2000:]
    assert "stopped answering" in bridge.log()
    # Ticks 0..49 answered, then 5 stepped on the held command, then the exit.
    assert [s.tick for s in client.states] == list(range(50 + 5))


def test_stand_hold_through_ros_and_lockstep_determinism(tmp_path, ros_context):
    # The bridge stops after 3.2 s (1600 ticks); ground truth is a stream (the test may
    # join a little late or drop a sample under load), so compare the ticks both runs saw.
    params = {"initial_pose": "standing", "duration_s": 3.2, "seed": 4}
    done = lambda c: len(c.states) >= 1600 and len(c.truth) >= 1400  # noqa: E731
    first, _ = _run(tmp_path, lambda s: stand_command(), params, until=done, name="first")
    heights = np.array([t.position[2] for t in first.truth[500:1500]])
    assert np.ptp(heights) < 0.01, "base height varies by more than 1 cm while standing"
    assert [s.tick for s in first.states[:1500]] == list(range(1500)), "a tick was skipped"

    # Second run with the other core busy: bit-identical trajectory.
    busy = multiprocessing.Process(target=_burn_cpu, args=(20.0,), daemon=True)
    busy.start()
    try:
        second, _ = _run(tmp_path, lambda s: stand_command(), params, until=done, name="second")
    finally:
        busy.terminate()
    a = {round(t.stamp / C.CONTROL_DT): np.concatenate([t.position, t.quaternion]) for t in first.truth}
    b = {round(t.stamp / C.CONTROL_DT): np.concatenate([t.position, t.quaternion]) for t in second.truth}
    ticks = sorted(set(a) & set(b))
    assert len(ticks) >= 1300 and ticks[-1] >= 1500
    np.testing.assert_array_equal(np.array([a[k] for k in ticks]), np.array([b[k] for k in ticks]))


def _burn_cpu(seconds: float) -> None:
    end = time.monotonic() + seconds
    x = 0
    while time.monotonic() < end:
        x += 1


def test_garbage_commands_are_rejected_and_the_last_valid_one_held(tmp_path, ros_context):
    def policy(state):
        if state.tick % 100 == 30:
            return [b"\x00\x01\x00\x00not a LowCmd", stand_command()]  # undecodable, then valid
        if state.tick % 50 == 7:
            bad = stand_command()
            bad.q[3] = np.nan if state.tick % 100 == 7 else bad.q[3]
            bad.kp[:] = 1e6 if state.tick % 100 == 57 else bad.kp
            return bad
        return stand_command()

    client, _ = _run(tmp_path, policy, {"initial_pose": "standing"},
                     until=lambda c: len(c.states) > 1000 and int(c.diagnostics.get("tick", 0)) > 1000)
    assert int(client.diagnostics["undecodable_commands"]) >= 9, client.diagnostics
    rejected = int(client.diagnostics["rejected_commands"])
    assert rejected >= 18, client.diagnostics  # ticks 7, 57, 107, ... up to > 1000
    heights = np.array([t.position[2] for t in client.truth[200:1000]])
    assert np.ptp(heights) < 0.01, "rejected commands disturbed the stand"


def test_command_timeout_puts_the_motors_in_damping(tmp_path, ros_context):
    # Answer 200 ticks, then go silent: after lockstep timeouts (0.05 s wall each) the
    # bridge steps with the held command and, after command_timeout_s of sim time, damps.
    client, _ = _run(tmp_path, lambda s: stand_command() if s.tick < 200 else None,
                     {"initial_pose": "standing", "lockstep_timeout_s": 0.02, "command_timeout_s": 0.1,
                      "lockstep_max_consecutive_timeouts": 0},
                     until=lambda c: c.diagnostics.get("damping") == "1", timeout=60.0)
    assert int(client.diagnostics["command_timeouts"]) >= 1
    assert int(client.diagnostics["lockstep_timeouts"]) >= 50


def test_push_and_payload_services(tmp_path, ros_context):
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node",
                         {"initial_pose": "standing"}, tmp_path / "bridge.log")
    client = BridgeClient(lambda s: stand_command())
    executor = SingleThreadedExecutor()
    executor.add_node(client)
    push = client.create_client(ApplyPush, "/sim/apply_push")
    payload = client.create_client(SetPayload, "/sim/set_payload")
    try:
        assert spin_until(client, lambda: len(client.truth) > 300 and push.service_is_ready()
                          and payload.service_is_ready(), 60.0, executor), bridge.log()[-2000:]
        future = payload.call_async(SetPayload.Request(mass_kg=5.0, offset=Vector3(x=0.0, y=0.0, z=0.05)))
        assert spin_until(client, future.done, 10.0, executor)
        assert future.result().success
        assert future.result().total_mass_kg == pytest.approx(TOTAL_MASS + 5.0, abs=1e-6)
        n_before = len(client.truth)
        before = client.truth[-1].linear_velocity_world[0]
        future = push.call_async(ApplyPush.Request(force=Vector3(x=60.0), duration_s=0.2))
        assert spin_until(client, future.done, 10.0, executor) and future.result().success
        # The bridge serves services between ticks, up to spin_others' period (0.1 s wall)
        # late, while the sim runs on: the push starts at some tick before the answer, so
        # watch 0.3 s of sim time (150 samples at 500 Hz) from the answer on.
        n_answered = len(client.truth)
        assert spin_until(client, lambda: len(client.truth) > n_answered + 150, 20.0, executor)
        peak = max(t.linear_velocity_world[0] for t in client.truth[n_before:])
        # F t / m = 60 * 0.2 / 20.2 = 0.59 m/s on a free body; the stance feet resist, so less.
        assert peak - before > 0.1
        assert peak - before < 60.0 * 0.2 / (TOTAL_MASS + 5.0) + 0.05
    finally:
        bridge.stop()
        client.destroy_node()


def test_sensor_noise_is_switched_on_live_and_frozen_parameters_are_refused(tmp_path):
    """``ros2 param set /sim_bridge sensor_noise true`` on a running bridge: the encoders of a
    robot lying still (settling by less than 1e-4 rad a tick) scatter from then on with the
    configured std (0.0005 rad: the difference of two readings has std 0.0005 sqrt 2); the
    scenario is read-only."""
    rclpy.init()
    bridge = NodeProcess("sim_bridge_node", "sim_bridge_node",
                         {"mode": "realtime", "initial_pose": "lying", "duration_s": 0.0}, tmp_path / "bridge.log")
    node = TickNode("noise_probe")
    q: list[np.ndarray] = []
    node.create_tick_subscription(LowState, "/lowstate", lambda raw: q.append(decode_lowstate(raw).q.copy()),
                                  CONTROL_QOS, raw=True)
    executor = SingleThreadedExecutor()
    executor.add_node(node)

    def scatter(n: int) -> float:
        start = len(q)
        assert spin_until(node, lambda: len(q) >= start + n, 60.0, executor), bridge.log()[-2000:]
        return float(np.diff(np.array(q[start:start + n]), axis=0).std())

    try:
        assert spin_until(node, lambda: len(q) > 500, 60.0, executor), bridge.log()[-2000:]  # settled
        exact = scatter(200)
        noise_on, scenario = set_parameters(node, executor, "/sim_bridge", sensor_noise=True, scenario="slope")
        assert noise_on.successful, noise_on.reason
        assert not scenario.successful and "read-only" in scenario.reason
        spin_until(node, lambda: False, 0.5, executor)  # let the change land
        noisy = scatter(400)
    finally:
        bridge.stop()
        node.destroy_node()
        rclpy.shutdown()
    assert exact < 1e-4, exact  # the robot lying down, damped, still settles a little
    assert noisy == pytest.approx(0.0005 * np.sqrt(2), rel=0.25), noisy
