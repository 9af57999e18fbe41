"""bringup's up-front ``--record`` check, its signal handling and its CPU plan (go2_bringup.cli)."""

from __future__ import annotations

import signal

import pytest

pytest.importorskip("rclpy", reason="the cli module imports rclpy (run via scripts/test.py)")

from go2_bringup.cli import _Interrupted, _record_problem, _StopRequest  # noqa: E402


def test_a_new_bag_directory_is_fine_and_its_parents_are_created(tmp_path):
    assert _record_problem(tmp_path / "runs" / "bag") is None
    assert (tmp_path / "runs").is_dir()
    assert not (tmp_path / "runs" / "bag").exists()  # rosbag2 creates the bag directory itself


def test_an_existing_bag_directory_is_refused(tmp_path):
    (tmp_path / "bag").mkdir()
    assert "already exists" in _record_problem(tmp_path / "bag")


def test_a_parent_that_cannot_be_a_directory_is_refused(tmp_path):
    (tmp_path / "file").write_text("x")
    assert "cannot create" in _record_problem(tmp_path / "file" / "sub" / "bag")


def test_a_signal_is_raised_where_checked_not_in_the_handler(capsys):
    stop = _StopRequest()
    stop.check()  # nothing yet
    stop.handle(signal.SIGTERM, None)  # the handler itself only records it
    with pytest.raises(_Interrupted) as err:
        stop.check()
    assert err.value.signum == signal.SIGTERM and err.value.signal_name == "SIGTERM"
    assert capsys.readouterr().err == ""


def test_a_second_signal_or_one_during_the_stop_only_says_so(capsys):
    stop = _StopRequest()
    stop.handle(signal.SIGINT, None)
    stop.stopping = True
    stop.check()  # the stop is under way: no second interrupt
    stop.handle(signal.SIGINT, None)
    assert "still stopping" in capsys.readouterr().err
    assert stop.signum == signal.SIGINT
    with pytest.raises(_Interrupted) as err:
        stop.stopping = False
        stop.check()
    assert err.value.signal_name == "interrupted" and 128 + err.value.signum == 130


def test_cpu_plan_gives_the_mpc_a_cpu_of_its_own():
    from go2_bringup.cli import cpu_plan

    assert cpu_plan([0]) == {} and cpu_plan([]) == {}
    assert cpu_plan([0, 1]) == {"bridge": (0,), "estimator": (0,), "ccmpc": (1,)}
    assert cpu_plan([2, 5, 7, 9]) == {"bridge": (2,), "estimator": (2,), "ccmpc": (5,), "policy": (7,)}


def test_only_realtime_with_auto_pins(monkeypatch):
    from go2_bringup import cli

    monkeypatch.setattr(cli.os, "sched_getaffinity", lambda _pid: {0, 1}, raising=False)
    for argv, expected in ((["--mode", "realtime"], {"bridge": (0,), "estimator": (0,), "ccmpc": (1,)}),
                           (["--mode", "realtime", "--cpu-affinity", "none"], {}),
                           (["--mode", "lockstep"], {})):
        args = cli.build_parser().parse_args(["--controller", "mpc_pd", *argv])
        args.sched = "none"
        specs = cli._node_specs(args, "mpc_pd")
        assert {s.name: s.cpus for s in specs if s.cpus} == expected, argv


def test_a_ros_teardown_that_hangs_is_given_up_after_its_timeout():
    import threading
    import time

    from go2_bringup.cli import _shut_down_ros

    class Monitor:
        def __init__(self, hang: bool) -> None:
            self.hang, self.destroyed = hang, False

        def destroy_node(self) -> None:
            if self.hang:  # as Fast DDS 2.14's deadlock in a DataWriter's destructor
                threading.Event().wait()
            self.destroyed = True

    quick = Monitor(hang=False)
    assert _shut_down_ros(quick, timeout_s=5.0) and quick.destroyed
    start = time.monotonic()
    assert _shut_down_ros(Monitor(hang=True), timeout_s=0.3) is False
    assert 0.3 <= time.monotonic() - start < 2.0
    assert _shut_down_ros(None, timeout_s=5.0)  # stopped before the monitor existed


def test_realtime_factor_reaches_the_bridge_and_is_checked():
    from go2_bringup import cli

    def parse(*argv):
        args = cli.build_parser().parse_args(["--controller", "mpc_pd", *argv])
        args.sched = "none"
        return args

    args = parse("--mode", "realtime", "--realtime-factor", "0.7")
    assert cli._realtime_factor_problem(args) is None
    bridge = next(s for s in cli._node_specs(args, "mpc_pd") if s.name == "bridge")
    assert bridge.params["realtime_factor"] == 0.7
    assert cli._realtime_factor_problem(parse()) is None  # the default, lockstep
    assert "realtime only" in cli._realtime_factor_problem(parse("--realtime-factor", "0.5"))
    for bad in ("0", "-1", "0.05", "5", "nan"):
        assert "outside" in cli._realtime_factor_problem(parse("--mode", "realtime", "--realtime-factor", bad))


def test_bad_realtime_factor_exits_2_before_anything_starts(capsys):
    from go2_bringup import cli

    assert cli._bringup(["--mode", "realtime", "--realtime-factor", "9"], cli._StopRequest()) == 2
    assert "--realtime-factor: 9 is outside [0.1, 4]" in capsys.readouterr().err
