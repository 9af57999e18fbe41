"""A DDS teardown that never returns (Fast DDS 2.14's deadlock) is given up on: the
helper reports it in time, and ``ros2`` then leaves with its command's exit code."""

from __future__ import annotations

import threading
import time
from types import SimpleNamespace

import pytest

from go2_tools.dds_teardown import finish_within


def _hang() -> None:
    threading.Event().wait()  # as the deadlocked DataWriter destructor


def test_finish_within_gives_up_on_a_hung_teardown():
    done = []
    assert finish_within(lambda: done.append(1), timeout_s=5.0) and done == [1]
    start = time.monotonic()
    assert finish_within(_hang, timeout_s=0.3) is False
    assert 0.3 <= time.monotonic() - start < 2.0


@pytest.mark.filterwarnings("ignore::pytest.PytestUnhandledThreadExceptionWarning")
def test_finish_within_counts_a_raising_teardown_as_finished():
    def boom() -> None:
        raise RuntimeError("rcl error at shutdown")

    assert finish_within(boom, timeout_s=5.0)


def test_ros2_exits_with_the_command_code_after_a_hung_teardown(monkeypatch):
    pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")
    from go2_tools.ros2cli import _common, main as cli

    exits = []

    def fake_exit(code: int) -> None:
        exits.append(code)
        raise SystemExit(code)

    def command(_args) -> int:
        monkeypatch.setitem(_common._TEARDOWN, "hung", True)  # as ros_node after a hang
        return 3

    parser = cli.build_parser()
    monkeypatch.setattr(cli, "build_parser", lambda: parser)
    monkeypatch.setattr(parser, "parse_args", lambda _argv: SimpleNamespace(func=command))
    monkeypatch.setattr(cli.os, "_exit", fake_exit)
    monkeypatch.setenv("GO2_ROS2CLI", "builtin")
    with pytest.raises(SystemExit):
        cli.main(["topic", "list"])
    assert exits == [3]
    monkeypatch.setitem(_common._TEARDOWN, "hung", False)
    monkeypatch.setattr(parser, "parse_args", lambda _argv: SimpleNamespace(func=lambda _a: 0))
    assert cli.main(["topic", "list"]) == 0 and exits == [3]
