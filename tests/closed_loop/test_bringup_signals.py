"""``bringup.py`` stopped by Ctrl-C (SIGINT) or SIGTERM: a clean stop at any moment.

Whether the nodes are still importing their modules or the robot is walking, an
interrupted bringup exits with 128 + the signal number, prints no traceback (of
its own or of a node), leaves no node process behind, and -- once running --
writes its summary and a complete bag.  A second Ctrl-C during the stop does not
cut it short.
"""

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


class _Bringup:
    """One ``bringup.py`` process with its output collected line by line."""

    def __init__(self, tmp_path: Path, *args: str) -> None:
        self.summary = tmp_path / "summary.json"
        self.bag = tmp_path / "bag"
        self.lines: list[str] = []
        self._proc = subprocess.Popen(
            [sys.executable, str(REPO_ROOT / "scripts" / "bringup.py"), "--controller", "mpc_pd",
             "--duration", "60", "--record", str(self.bag), "--summary", str(self.summary), *args],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self._proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def wait_for(self, text: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while text not in self.output:
            assert self._proc.poll() is None, f"bringup exited before {text!r}:\n{self.output[-3000:]}"
            assert time.monotonic() < deadline, f"no {text!r} after {timeout} s:\n{self.output[-3000:]}"
            time.sleep(0.05)

    def signal(self, sig: int) -> None:
        self._proc.send_signal(sig)

    def finish(self, timeout: float = 60.0) -> int:
        try:
            code = self._proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._reader.join(timeout=5.0)
            pytest.fail(f"bringup still running {timeout} s after the signal; node processes left: "
                        f"{_node_processes()}\n{self.output[-4000:]}")
        self._reader.join(timeout=5.0)
        return code


def _node_processes() -> list[str]:
    """Command lines of this checkout's node processes that are still alive."""
    install = str(REPO_ROOT / "ros2_ws" / "install")
    found = []
    for proc in Path("/proc").iterdir():
        if not proc.name.isdigit() or int(proc.name) == os.getpid():
            continue
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            environ = (proc / "environ").read_bytes()
        except OSError:
            continue
        domain = f"ROS_DOMAIN_ID={os.environ.get('ROS_DOMAIN_ID', '')}".encode()
        if install in cmdline and domain in environ.split(b"\0"):
            found.append(cmdline)
    return found


def _assert_clean(run: _Bringup, code: int, sig: int) -> None:
    assert code == 128 + sig, run.output[-4000:]
    assert "Traceback" not in run.output, run.output[-6000:]
    assert "KeyboardInterrupt" not in run.output, run.output[-6000:]
    assert _node_processes() == []


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["sigint", "sigterm"])
def test_a_signal_during_start_up_stops_without_a_traceback(tmp_path, sig):
    run = _Bringup(tmp_path)
    # The bringup has printed its plan and started the nodes, which are importing
    # their modules now (a few seconds; the stack is not up yet).
    run.wait_for("bringup: controller", timeout=120.0)
    time.sleep(1.0)
    assert "LOCOMOTION" not in run.output
    run.signal(sig)
    _assert_clean(run, run.finish(), sig)
    assert "stopping the nodes" in run.output


def test_sigterm_while_walking_writes_the_summary_and_a_complete_bag(tmp_path):
    from go2_tools.bag_reader import BagReader

    run = _Bringup(tmp_path)
    run.wait_for("auto locomotion", timeout=180.0)
    time.sleep(2.0)
    run.signal(signal.SIGTERM)
    _assert_clean(run, run.finish(), signal.SIGTERM)
    summary = json.loads(run.summary.read_text())
    assert summary["fell"] is False
    assert 2.5 < summary["duration_s"] < 60.0  # stopped after locomotion started, long before the end
    with BagReader(run.bag) as reader:
        assert reader.complete, reader.problems
        lowstates = reader.topics["/go2/lowstate"].count
    # The bag holds the run up to the signal: most of its 500 Hz ticks.
    assert lowstates >= 0.8 * 500 * summary["duration_s"]


def test_a_second_ctrl_c_does_not_cut_the_stop_short(tmp_path):
    run = _Bringup(tmp_path)
    run.wait_for("auto locomotion", timeout=180.0)
    run.signal(signal.SIGINT)
    run.wait_for("stopping the nodes", timeout=10.0)
    run.signal(signal.SIGINT)
    _assert_clean(run, run.finish(), signal.SIGINT)
    assert "still stopping the nodes" in run.output
    # The stop went through: the nodes logged their statistics and the bag was closed.
    assert "[ccmpc]" in run.output and "stopped: {" in run.output
    assert "Recording stopped" in run.output
    assert json.loads(run.summary.read_text())["duration_s"] > 2.5
