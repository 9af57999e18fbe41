"""Realtime deadline handling that degrades instead of falling: a policy that stops answering
for a while (here: its process stopped with SIGSTOP) is bridged by the MPC's reference joint
positions (``safety.policy_fallback_age_ticks``), and the robot walks on; only a policy
gone for longer than ``safety.max_policy_age_ticks`` would damp the motors."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]


def _policy_pid(bringup_pid: int) -> int | None:
    """The policy node process started by the bringup ``bringup_pid`` (its child)."""
    executable = str(REPO_ROOT / "ros2_ws" / "install" / "policy_node" / "lib" / "policy_node" / "policy_node")
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().split(b"\0")
            ppid = int((proc / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue
        if ppid == bringup_pid and executable.encode() in cmdline:
            return int(proc.name)
    return None


def test_a_stopped_policy_is_bridged_by_the_mpc_reference_and_the_robot_walks_on(tmp_path):
    from harness import require_realtime_speed

    require_realtime_speed()
    summary = tmp_path / "summary.json"
    # Factor 0.5: sim time at half the wall clock, so that this 2-core VM keeps the deadlines
    # and only the stopped policy is late; 0.3 s of wall time stopped = 75 ticks of sim time.
    proc = subprocess.Popen([sys.executable, str(REPO_ROOT / "scripts" / "bringup.py"), "--controller", "ours",
                             "--mode", "realtime", "--realtime-factor", "0.5", "--duration", "7",
                             "--summary", str(summary)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True)
    reader.start()
    try:
        deadline = time.monotonic() + 180
        while not any("LOCOMOTION" in line for line in lines):
            assert proc.poll() is None and time.monotonic() < deadline, "".join(lines)[-4000:]
            time.sleep(0.05)
        time.sleep(2.0)  # walking for 1 s of sim time
        pid = _policy_pid(proc.pid)
        assert pid is not None, "no policy process"
        os.kill(pid, signal.SIGSTOP)
        time.sleep(0.3)
        os.kill(pid, signal.SIGCONT)
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
        reader.join(timeout=5)
    output = "".join(lines)
    assert code == 0, output[-4000:]
    s = json.loads(summary.read_text())
    fallback = s["deadline_misses_detail"]["policy_fallback_ticks"]
    # At least the 75 stopped ticks beyond the 25 the action is used for (plus any other
    # late action on the way).
    assert fallback >= 50, (fallback, output[-3000:])
    assert "policy action stale" not in output
    assert not s["fell"], output[-3000:]
    assert "the LLC held the MPC's reference joint positions" in output
