"""Stop signals while a node is being built (go2_common.ros_support): the signal's
KeyboardInterrupt may come out of a pybind11 call of rclpy as a RuntimeError, which is
then recognised as the stop, not an error.  Runs in a fresh interpreter (rclpy.init, no node)."""

from __future__ import annotations

import subprocess
import sys

SCRIPT = """
import os, signal, sys
from go2_common import ros_support as rs
rs._init_with_interrupt_signals(None)
before = rs._stopped_while_loading(RuntimeError("Unable to convert call argument"))
if sys.argv[1] == "signal":
    try:
        os.kill(os.getpid(), signal.SIGTERM)
        signal.pause()
    except KeyboardInterrupt:
        pass
print(before, rs._stopped_while_loading(RuntimeError("Unable to convert call argument")),
      rs._stopped_while_loading(ValueError("other")))
"""


def _run(mode: str) -> str:
    run = subprocess.run([sys.executable, "-c", SCRIPT, mode], capture_output=True, text=True, timeout=60, check=False)
    assert run.returncode == 0, run.stderr
    return run.stdout.strip()


def test_a_runtime_error_after_a_stop_signal_during_loading_is_the_stop():
    assert _run("signal") == "False True False"


def test_without_a_stop_signal_a_runtime_error_stays_an_error():
    assert _run("none") == "False False False"
