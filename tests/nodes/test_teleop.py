"""scripts/teleop.py driven through a pseudo-terminal, as a user's keyboard would: key
presses change /cmd_vel (within the acceleration limit), and "1" calls the real LLC's
stand_up service."""

from __future__ import annotations

import os
import pty
import subprocess
import sys
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from geometry_msgs.msg import Twist  # noqa: E402

from go2_common.ros_support import COMMAND_QOS  # noqa: E402
from harness import REPO_ROOT, NodeProcess, spin_until  # noqa: E402

pytestmark = pytest.mark.dds


def test_teleop_keys_change_cmd_vel_and_call_the_llc(tmp_path):
    rclpy.init()
    node = rclpy.create_node("teleop_listener")
    received: list[tuple[float, float, float, float]] = []  # (time, vx, vy, wz)
    node.create_subscription(Twist, "/cmd_vel", lambda m: received.append(
        (time.monotonic(), m.linear.x, m.linear.y, m.angular.z)), COMMAND_QOS)
    llc = NodeProcess("state_estimator_node", "state_estimator_node", {"llc.controller": "mpc_pd"},
                      tmp_path / "estimator.log")
    leader, follower = pty.openpty()
    # The LLC runs without a namespace here (bringup's is /go2).
    teleop = subprocess.Popen([sys.executable, str(REPO_ROOT / "scripts" / "teleop.py"), "--namespace", "/"],
                              stdin=follower, stdout=follower, stderr=follower, close_fds=True,
                              start_new_session=True)
    os.close(follower)
    output = bytearray()

    def read_output() -> None:
        import select  # noqa: PLC0415

        while select.select([leader], [], [], 0.0)[0]:
            try:
                output.extend(os.read(leader, 4096))
            except OSError:
                return

    def keys(text: str, pause_s: float = 0.1) -> None:
        """Type ``text`` key by key (an escape sequence is one key, as a terminal sends it)."""
        for key in ([text] if text.startswith("\x1b") else text):
            os.write(leader, key.encode())
            time.sleep(pause_s)

    try:
        assert spin_until(node, lambda: len(received) > 5, timeout=60.0), output.decode(errors="replace")
        keys("www")  # target vx 0.3 m/s
        assert spin_until(node, lambda: received[-1][1] >= 0.3 - 1e-9, timeout=10.0), received[-3:]
        keys("q")  # and turn left, 0.2 rad/s
        assert spin_until(node, lambda: received[-1][3] >= 0.2 - 1e-9, timeout=10.0), received[-3:]
        keys(" ")  # stop
        assert spin_until(node, lambda: received[-1][1:] == (0.0, 0.0, 0.0), timeout=10.0), received[-3:]
        keys("\x1b[A", pause_s=0.0)  # arrow up: vx 0.1
        ok = spin_until(node, lambda: received[-1][1] >= 0.1 - 1e-9, timeout=10.0)
        read_output()
        assert ok, (received[-3:], output.decode(errors="replace")[-1500:])
        # The LLC's service: wait until teleop's client sees it, then "1" (stand up).
        deadline = time.monotonic() + 30.0
        while "stand-up requested" not in llc.log() and time.monotonic() < deadline:
            keys("1", pause_s=1.0)
            read_output()
        assert "service: stand-up requested" in llc.log(), (llc.log()[-2000:], output.decode(errors="replace"))
        keys("\x1b", pause_s=0.0)  # Esc: quit
        assert teleop.wait(timeout=20) == 0
        spin_until(node, lambda: received[-1][1:] == (0.0, 0.0, 0.0), timeout=5.0)
    finally:
        if teleop.poll() is None:
            teleop.kill()
        read_output()
        os.close(leader)
        llc.stop()
        node.destroy_node()
        rclpy.shutdown()

    text = output.decode(errors="replace")
    assert "stand_up: ok" in text, text[-2000:]
    # Never faster than the limit: 0.5 m/s^2 (vx), 1 rad/s^2 (wz) at 20 Hz -- but for the
    # zero command on exit, which stops at once.
    for (t0, vx0, _, wz0), (t1, vx1, _, wz1) in zip(received[:-1], received[1:-1]):
        assert abs(vx1 - vx0) <= 0.025 + 1e-9 and abs(wz1 - wz0) <= 0.05 + 1e-9
    assert received[-1][1:] == (0.0, 0.0, 0.0)  # the zero command on exit
