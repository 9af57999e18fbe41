"""policy_node over real DDS: one action per 10 ticks, waits for its inputs, never NaN.

The node runs as its own process with a freshly exported, randomly initialised
actor (``policy_io.make_actor`` + ``export_policy``, the export of training).  The
test process plays the bridge (/lowstate, raw CDR) and the MPC (/ccmpc/output)
and records /policy/action.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from go2_common import constants as C  # noqa: E402
from go2_common import conversions as cv  # noqa: E402
from go2_common.fast_cdr import encode_lowstate  # noqa: E402
from go2_common.ros_support import CONTROL_QOS  # noqa: E402
from go2_common.tick_node import TickNode  # noqa: E402
from go2_common.types import LowStateData, MpcOutputData  # noqa: E402
from go2_msgs.msg import LowState, MpcOutput, PolicyAction  # noqa: E402

from harness import NodeProcess, spin_until  # noqa: E402

#: This test plays the bridge and the MPC itself: the node takes their topics directly
#: (the stack feeds it through the LLC's relay, go2_common.names).
DIRECT = {"lowstate_topic": "/lowstate", "mpc_output_topic": "/ccmpc/output"}

pytestmark = pytest.mark.dds


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory):
    from policy_node.env import EnvConfig
    from policy_node.policy_io import export_policy, make_actor, policy_meta

    cfg = EnvConfig()
    meta = policy_meta("ours", cfg.observation, cfg.action, ((-0.5, 1.0), (-0.5, 0.5), (-1.0, 1.0)))
    return export_policy(make_actor(hidden_dims=(64, 32), seed=0), tmp_path_factory.mktemp("pol") / "policy.pt",
                         meta)


class Feeder(TickNode):
    def __init__(self):
        super().__init__("policy_test_feeder")
        self.actions: list = []
        self.pub_state = self.create_publisher(LowState, "/lowstate", CONTROL_QOS)
        self.pub_mpc = self.create_publisher(MpcOutput, "/ccmpc/output", CONTROL_QOS)
        self.sub = self.create_tick_subscription(PolicyAction, "/policy/action", self.actions.append, CONTROL_QOS)

    def connected(self) -> bool:
        return (self.pub_state.get_subscription_count() > 0 and self.pub_mpc.get_subscription_count() > 0
                and self.sub.get_publisher_count() > 0)

    def state(self, tick, q=None):
        q = C.DEFAULT_JOINT_POSITIONS + 0.02 * np.sin(0.1 * tick + np.arange(12)) if q is None else q
        self.pub_state.publish(encode_lowstate(LowStateData(
            tick=tick, stamp=tick * C.CONTROL_DT, q=q, dq=0.1 * np.cos(0.1 * tick + np.arange(12)),
            quaternion=np.array([1.0, 0.0, 0.0, 0.0]), gyroscope=np.array([0.01, -0.02, 0.03]),
            accelerometer=np.array([0.0, 0.0, 9.81]), foot_force=np.full(4, 40.0))))

    def mpc(self, tick):
        contact = np.array([1.0, 0.0, 0.0, 1.0]) if (tick // 100) % 2 == 0 else np.array([0.0, 1.0, 1.0, 0.0])
        self.pub_mpc.publish(cv.mpc_output_to_msg(MpcOutputData(
            tick=tick, stamp=tick * C.CONTROL_DT, tau_ff=np.zeros(12), q_ref=C.DEFAULT_JOINT_POSITIONS + 0.05,
            contact=contact, phase_time_left=np.full(4, 0.2 - (tick % 100) * C.CONTROL_DT))))


def _ticks(feeder):
    return [int(a.tick) for a in feeder.actions]


def _spin(feeder, executor, predicate, timeout):
    return spin_until(feeder, predicate, timeout, executor)


@pytest.fixture
def ros():
    rclpy.init()
    feeder = Feeder()
    executor = SingleThreadedExecutor()
    executor.add_node(feeder)
    yield feeder, executor
    feeder.destroy_node()
    rclpy.shutdown()


def test_lockstep_one_action_per_policy_tick_waits_for_mpc_never_nan(tmp_path, ros, policy_file):
    feeder, executor = ros
    node = NodeProcess("policy_node", "policy_node",
                       {"policy_path": str(policy_file), "mode": "lockstep", "input_timeout_s": 20.0, **DIRECT},
                       tmp_path / "policy.log")
    try:
        assert _spin(feeder, executor, feeder.connected, 30.0), node.log()[-3000:]
        # Tick 0 needs no MPC output, but it is answered only once one has reached the node
        # (its /ccmpc/output subscription is matched): not while the bridge repeats tick 0 ...
        feeder.state(0)
        _spin(feeder, executor, lambda: bool(feeder.actions), 0.5)
        feeder.state(0)
        _spin(feeder, executor, lambda: bool(feeder.actions), 0.5)
        assert _ticks(feeder) == []
        # ... but as soon as the MPC's answer to tick 0 arrives.
        feeder.mpc(0)
        assert _spin(feeder, executor, lambda: _ticks(feeder) == [0], 10.0), node.log()[-3000:]
        # A republished tick 0 (the bridge repeats it until the stack answers) is answered again.
        feeder.state(0)
        assert _spin(feeder, executor, lambda: _ticks(feeder) == [0, 0], 10.0), node.log()[-3000:]
        for k in range(1, 10):
            feeder.mpc(k - 1)
            feeder.state(k)
        # Tick 10 before the MPC output of tick 9: the node waits ...
        feeder.state(10)
        _spin(feeder, executor, lambda: len(feeder.actions) > 2, 0.5)
        assert _ticks(feeder) == [0, 0]
        # ... an undecodable MPC output is not it (counted and logged, not fatal) ...
        feeder.pub_mpc.publish(b"\x00\x01\x00\x00not an MpcOutput")
        _spin(feeder, executor, lambda: len(feeder.actions) > 2, 0.3)
        assert _ticks(feeder) == [0, 0]
        # ... and answers once it arrives.
        feeder.mpc(9)
        assert _spin(feeder, executor, lambda: _ticks(feeder) == [0, 0, 10], 10.0), node.log()[-3000:]
        for k in range(11, 61):
            feeder.mpc(k - 1)
            # A NaN LowState on policy tick 30: the node still answers, with a finite action.
            feeder.state(k, q=np.full(12, np.nan) if k == 30 else None)
            if k % 10 == 0:
                assert _spin(feeder, executor, lambda: len(feeder.actions) == k // 10 + 2, 10.0), \
                    (_ticks(feeder), node.log()[-3000:])
        _spin(feeder, executor, lambda: False, 0.3)
    finally:
        node.stop()
    assert _ticks(feeder) == [0, 0, 10, 20, 30, 40, 50, 60]
    feeder.actions.pop(0)
    actions = np.array([a.action for a in feeder.actions])
    assert np.all(np.isfinite(actions))
    assert np.all(actions >= C.JOINT_LOWER_LIMITS) and np.all(actions <= C.JOINT_UPPER_LIMITS)
    np.testing.assert_array_equal(actions[3], actions[2])  # tick 30: the last good action
    assert all(math.isfinite(a.inference_time_ms) and 0 < a.inference_time_ms < 50 for a in feeder.actions)
    assert feeder.actions[1].header.stamp.nanosec == 20_000_000  # stamp of LowState tick 10
    assert "inference" in node.log() or "stopped" in node.log()
    assert "undecodable /ccmpc/output ignored" in node.log()


def test_realtime_waits_until_inputs_are_present_and_valid(tmp_path, ros, policy_file):
    feeder, executor = ros
    node = NodeProcess("policy_node", "policy_node",
                       {"policy_path": str(policy_file), "mode": "realtime", "timing_log_period_s": 0.5,
                        **DIRECT},
                       tmp_path / "policy.log")
    try:
        assert _spin(feeder, executor, feeder.connected, 30.0), node.log()[-3000:]
        for k in range(0, 41):  # LowStates only: no MPC output, nothing may be published
            feeder.state(k)
            time.sleep(0.002)
        _spin(feeder, executor, lambda: bool(feeder.actions), 1.0)
        assert feeder.actions == []
        for k in range(41, 101):
            feeder.mpc(k - 1)
            feeder.state(k)
            time.sleep(0.002)
        assert _spin(feeder, executor, lambda: len(feeder.actions) >= 5, 10.0), node.log()[-3000:]
    finally:
        node.stop()
    ticks = _ticks(feeder)
    assert all(t % 10 == 0 and t >= 50 for t in ticks) and len(set(ticks)) == len(ticks)
    assert np.all(np.isfinite([a.action for a in feeder.actions]))
    assert "waiting for valid inputs" in node.log()
