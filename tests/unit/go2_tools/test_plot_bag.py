"""plot_bag on a synthetic bag of the stack's topics, and on one lacking most of them."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the built workspace (run via scripts/test.py)")

from geometry_msgs.msg import Twist  # noqa: E402
from go2_msgs.msg import LowState, MpcOutput, PolicyAction  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from go2_tools.bag_recorder import BagWriter  # noqa: E402
from go2_tools.plot_bag import main, plot_bag  # noqa: E402

#: Bag (receive) time of the first message; header stamps are sim time from 0, as in the
#: stack (the plots must use the stamps, and put the header-less /cmd_vel on that axis).
T0 = 1_700_000_000_000_000_000


def _stamp(msg, ns: int):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns - T0, 1_000_000_000)
    return msg


def _make_bag(path, with_mpc: bool = True):
    with BagWriter(path, "mcap") as w:
        w.add_topic("/sim/ground_truth", "nav_msgs/msg/Odometry")
        w.add_topic("/lowstate", "go2_msgs/msg/LowState")
        w.add_topic("/cmd_vel", "geometry_msgs/msg/Twist")
        w.add_topic("/policy/action", "go2_msgs/msg/PolicyAction")
        if with_mpc:
            w.add_topic("/ccmpc/output", "go2_msgs/msg/MpcOutput")
        w.write("/cmd_vel", T0, serialize_message(Twist()))
        cmd = Twist()
        cmd.linear.x = 0.5
        w.write("/cmd_vel", T0 + 100_000_000, serialize_message(cmd))
        for i in range(200):
            ns = T0 + i * 2_000_000
            phase = (i // 100) % 2
            odom = _stamp(Odometry(), ns)
            odom.twist.twist.linear.x = 0.5 * min(1.0, i / 100)
            w.write("/sim/ground_truth", ns, serialize_message(odom))
            low = _stamp(LowState(), ns)
            for j, motor in enumerate(low.motor_state):
                motor.q = 0.1 * j + 0.05 * math.sin(i / 10)
            low.foot_force = [40.0 * phase, 40.0 * (1 - phase), 40.0 * (1 - phase), 40.0 * phase]
            w.write("/lowstate", ns, serialize_message(low))
            if with_mpc:
                mpc = _stamp(MpcOutput(), ns)
                mpc.grf = [1.0, 2.0, 30.0] * 4
                mpc.tau_ff = [0.1 * j for j in range(12)]
                mpc.q_ref = [0.1 * j for j in range(12)]
                mpc.contact = [phase, 1 - phase, 1 - phase, phase]
                w.write("/ccmpc/output", ns, serialize_message(mpc))
            if i % 10 == 0:
                act = _stamp(PolicyAction(), ns)
                act.action = [0.1 * j + 0.02 for j in range(12)]
                w.write("/policy/action", ns, serialize_message(act))


def test_all_plots(tmp_path):
    _make_bag(tmp_path / "bag")
    lines = []
    written = plot_bag(tmp_path / "bag", tmp_path / "out", leg="RL", log=lines.append)
    names = sorted(p.name for p in written)
    assert names == ["contact.png", "grf.png", "joints_RL.png", "tau_ff.png", "velocity.png"]
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    assert not any(line.startswith("skipped") for line in lines)


def test_time_axis_is_sim_time_and_command_is_mapped(tmp_path):
    from go2_tools.bag_reader import BagReader
    from go2_tools.plot_bag import DEFAULT_TOPICS, _extract

    _make_bag(tmp_path / "bag")
    with BagReader(tmp_path / "bag") as bag:
        data = _extract(bag, dict(DEFAULT_TOPICS), "header", [])
    assert data["ground_truth"].t[0] == 0.0 and abs(data["ground_truth"].t[-1] - 0.398) < 1e-9
    assert data["cmd_vel"].t[0] == T0 * 1e-9  # receive time: mapped onto sim time in the plot


def test_missing_topics_are_skipped_with_a_note(tmp_path, capsys):
    _make_bag(tmp_path / "bag", with_mpc=False)
    assert main([str(tmp_path / "bag"), "-o", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "skipped grf.png: no /ccmpc/output" in out
    assert "skipped tau_ff.png" in out
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "contact.png", "joints_FR.png", "velocity.png"]
