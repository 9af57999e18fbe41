"""Lockstep: the LLC node uses exactly the inputs due at a tick, however early newer ones arrive.

In-process (no DDS traffic: the node's handlers are called directly).  Tick k is answered
with the MPC output of k - mpc_latency_ticks (2) even when that of k - 1 has already
arrived (the MPC and the bridge race for it); the early one is used from tick k + 1 on.
"""

from __future__ import annotations

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")
pytest.importorskip("go2_msgs.msg", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.parameter import Parameter  # noqa: E402

from go2_common import constants as C  # noqa: E402
from go2_common.types import LowStateData, MpcOutputData, PolicyActionData  # noqa: E402


def _lowstate(tick: int) -> LowStateData:
    return LowStateData(tick=tick, stamp=tick * C.CONTROL_DT, q=C.DEFAULT_JOINT_POSITIONS.copy(),
                        dq=np.zeros(12), quaternion=np.array([1.0, 0.0, 0.0, 0.0]),
                        gyroscope=np.zeros(3), accelerometer=np.array([0.0, 0.0, 9.81]),
                        foot_force=np.full(4, 40.0))


def _mpc(tick: int) -> MpcOutputData:
    return MpcOutputData(tick=tick, stamp=tick * C.CONTROL_DT, tau_ff=np.full(12, 0.01 * tick),
                         q_ref=C.DEFAULT_JOINT_POSITIONS.copy(), dq_ref=np.zeros(12),
                         contact=np.ones(4), phase_time_left=np.full(4, 0.2))


@pytest.fixture
def node_factory():
    from state_estimator_node.node import StateEstimatorNode

    rclpy.init()
    nodes = []

    def make(controller: str, mode: str = "lockstep"):
        node = StateEstimatorNode(parameter_overrides=[
            Parameter("llc.controller", value=controller), Parameter("mode", value=mode),
            Parameter("mpc_latency_ticks", value=2), Parameter("policy_latency_ticks", value=1),
            Parameter("policy_period_ticks", value=10)])
        nodes.append(node)
        return node

    yield make
    for node in nodes:
        node.destroy_node()
    rclpy.shutdown()


def _mpc_tick_at_each_tick(node, order):
    """Run ``order`` (("ls", k) / ("mpc", k) / ("pol", k) events); the core's MPC tick when each
    LowState tick was answered."""
    used = {}
    process = node._process

    def spy(state):
        used[state.tick] = (node.core.safety.mpc.tick if node.core.safety.mpc else None,
                            node.core.safety.policy.tick if node.core.safety.policy else None)
        process(state)

    node._process = spy
    for kind, k in order:
        {"ls": lambda: node._on_lowstate(_lowstate(k)), "mpc": lambda: node._on_mpc(_mpc(k)),
         "pol": lambda: node._on_policy(PolicyActionData(tick=k, stamp=k * C.CONTROL_DT,
                                                         action=C.DEFAULT_JOINT_POSITIONS.copy()))}[kind]()
    return used


def test_an_early_mpc_output_waits_for_the_tick_it_is_due_for(node_factory):
    node = node_factory("mpc_pd")
    bridge_first = [("ls", 0), ("mpc", 0), ("ls", 1)]
    mpc_first = list(bridge_first)
    for k in range(2, 8):
        bridge_first += [("ls", k), ("mpc", k - 1)]  # the LowState of k before the output of k - 1
        mpc_first += [("mpc", k - 1), ("ls", k)]  # ... and the other way round
    used = _mpc_tick_at_each_tick(node, mpc_first)
    assert used == {0: (0, None), 1: (0, None), **{k: (k - 2, None) for k in range(2, 8)}}
    other = _mpc_tick_at_each_tick(node_factory("mpc_pd"), bridge_first)
    assert other == used


def test_an_early_policy_action_waits_too(node_factory):
    """Tick 10 waits for MPC output 8; meanwhile the policy answers LowState 10 (its action is
    due from tick 11 on) and MPC output 9 arrives: tick 10 still uses action 0 and output 8."""
    node = node_factory("ours")
    order = [("ls", 0), ("mpc", 0), ("pol", 0), ("ls", 1)]
    for k in range(2, 10):
        order += [("mpc", k - 1), ("ls", k)] if k != 9 else [("ls", 9)]  # output 8 is late
    order += [("ls", 10), ("pol", 10), ("mpc", 8), ("mpc", 9), ("ls", 11), ("mpc", 10), ("ls", 12)]
    used = _mpc_tick_at_each_tick(node, order)
    assert used[9] == (7, 0) and used[10] == (8, 0) and used[11] == (9, 10) and used[12] == (10, 10)


def test_realtime_mode_still_uses_what_has_arrived(node_factory):
    node = node_factory("mpc_pd", mode="realtime")
    node._on_mpc(_mpc(5))
    assert node.core.safety.mpc is not None and node.core.safety.mpc.tick == 5


@pytest.mark.parametrize("mode, inputs_wake", [("lockstep", True), ("realtime", False)])
def test_mpc_and_policy_inputs_wake_the_node_only_in_lockstep(node_factory, mode, inputs_wake):
    """Lockstep waits for the inputs due at a tick, so they must wake the node; realtime
    takes them on the LowState's wake-up (passive), one wake-up per tick fewer."""
    node = node_factory("ours", mode=mode)
    wakes = {t.subscription.topic_name: t.wakes for t in node._tick_subs}
    assert wakes == {"/lowstate": True, "/ccmpc/output": inputs_wake, "/policy/action": inputs_wake}


class _Recorder:
    def __init__(self, name: str, log: list) -> None:
        self.name, self.log = name, log

    def publish(self, msg) -> None:
        self.log.append((self.name, msg))


def test_realtime_sends_the_estimate_before_the_command_and_the_same_bytes(node_factory):
    """Realtime splits a tick (estimate, publish, command, publish); lockstep sends the
    command first.  Given the same inputs both send byte-identical messages."""
    sent = {}
    for mode in ("lockstep", "realtime"):
        node = node_factory("mpc_pd", mode=mode)
        log = sent[mode] = []
        node._pub_cmd, node._pub_est = _Recorder("cmd", log), _Recorder("est", log)
        node._pub_odom = node._pub_tf = node._pub_joints = _Recorder("odom", [])
        for k in range(1, 40):
            node.core.on_mpc_output(_mpc(k - 1))
            node._process(_lowstate(k))
    assert [name for name, _ in sent["realtime"][:4]] == ["est", "cmd", "est", "cmd"]
    assert [name for name, _ in sent["lockstep"][:4]] == ["cmd", "est", "cmd", "est"]
    for name in ("cmd", "est"):
        lock = [m for n, m in sent["lockstep"] if n == name]
        real = [m for n, m in sent["realtime"] if n == name]
        assert len(lock) == len(real) == 39 and lock == real


def test_repeated_answers_to_tick_0_are_counted_not_fed(node_factory):
    """At start-up the bridge repeats LowState 0 and the estimator resends estimate 0, so the
    MPC and the policy answer tick 0 more than once: the repeats change nothing and are
    counted (``repeated_inputs``), not rejected as duplicates with a warning."""
    node = node_factory("ours")
    order = [("ls", 0), ("mpc", 0), ("mpc", 0), ("pol", 0), ("pol", 0), ("ls", 0), ("mpc", 0), ("ls", 1)]
    for k in range(2, 5):
        order += [("mpc", k - 1), ("ls", k)]
    used = _mpc_tick_at_each_tick(node, order)
    assert used == {0: (0, 0), 1: (0, 0), 2: (0, 0), 3: (1, 0), 4: (2, 0)}
    assert node.stats["repeated_inputs"] == 3
    assert node.core.safety.pop_rejections() == []


def test_a_newer_lowstate_does_not_restart_the_wait_for_a_missing_input(node_factory):
    """The bridge steps on after its own lockstep timeout while the LLC still waits for a
    dead MPC: the newer LowState replaces the pending one, but the input timeout keeps
    counting from the first (restarting it, the LLC waited forever, 2 s per bridge step)."""
    import time  # noqa: PLC0415

    node = node_factory("mpc_pd")
    for k in range(3):
        node._on_mpc(_mpc(k))
        node._on_lowstate(_lowstate(k))
    node._on_lowstate(_lowstate(5))  # needs the MPC output of tick 3, which never comes
    assert node._pending is not None and node._pending.tick == 5
    first_since = node._pending_since
    time.sleep(0.01)
    node._on_lowstate(_lowstate(6))  # the bridge stepped on
    assert node._pending.tick == 6 and node._pending_since == first_since
