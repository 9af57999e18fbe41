"""bin/ros2 dispatch: a real ros2cli (native ROS install) wins unless GO2_ROS2CLI=builtin."""

from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import pytest

from go2_tools.ros2cli import main as cli

REPO = Path(__file__).resolve().parents[3]


def _fake_spec(found: bool):
    real = importlib.util.find_spec

    def find_spec(name, *args, **kwargs):
        if name == "ros2cli":
            return object() if found else None
        return real(name, *args, **kwargs)

    return find_spec


def test_builtin_without_ros2cli(monkeypatch):
    monkeypatch.delenv(cli.FORCE_BUILTIN, raising=False)
    monkeypatch.setattr(importlib.util, "find_spec", _fake_spec(False))
    assert cli.real_ros2cli_command(["topic", "list"]) is None


def test_real_ros2_on_path_is_preferred_but_not_our_wrapper(monkeypatch, tmp_path):
    monkeypatch.delenv(cli.FORCE_BUILTIN, raising=False)
    monkeypatch.setattr(importlib.util, "find_spec", _fake_spec(True))
    native = tmp_path / "opt_ros_bin"
    native.mkdir()
    (native / "ros2").write_text("#!/usr/bin/python3\nfrom ros2cli.cli import main\n")
    (native / "ros2").chmod(0o755)
    # bin/ros2 (this project's wrapper) comes first on PATH, as runtime_env puts it.
    monkeypatch.setenv("PATH", os.pathsep.join([str(REPO / "bin"), str(native)]))
    assert cli.real_ros2cli_command(["topic", "list"]) == [str(native / "ros2"), "topic", "list"]
    # No system ros2 script: run ros2cli's main with this interpreter.
    monkeypatch.setenv("PATH", str(REPO / "bin"))
    command = cli.real_ros2cli_command(["node", "list"])
    assert command[1] == "-c" and "ros2cli.cli" in command[2] and command[-2:] == ["node", "list"]
    # Forced builtin.
    monkeypatch.setenv(cli.FORCE_BUILTIN, "builtin")
    assert cli.real_ros2cli_command(["node", "list"]) is None


def test_parser_knows_the_verbs():
    parser = cli.build_parser()
    args = parser.parse_args(["topic", "echo", "/x", "std_msgs/msg/String", "--once",
                              "--field", "data", "--qos-reliability", "best_effort"])
    assert args.once and args.field == "data" and args.qos_reliability == "best_effort"
    args = parser.parse_args(["bag", "record", "-a", "-s", "sqlite3", "-o", "out"])
    assert args.all and args.storage == "sqlite3"
    args = parser.parse_args(["bag", "record", "/a"])
    assert args.storage == "mcap"  # Jazzy's default
    args = parser.parse_args(["run", "pkg", "exe", "--flag", "x"])
    assert args.argv == ["--flag", "x"]
    with pytest.raises(SystemExit):
        parser.parse_args(["topic", "nosuchverb"])
