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
        args = cli.parse_args(["--controller", "mpc_pd", *argv])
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
        args = cli.parse_args(["--controller", "mpc_pd", *argv])
        args.sched = "none"
        return args

    args = parse("--mode", "realtime", "--realtime-factor", "0.7")
    assert cli._realtime_factor_problem(args) is None
    bridge = next(s for s in cli._node_specs(args, "mpc_pd") if s.name == "bridge")
    assert bridge.params["realtime_factor"] == 0.7
    assert cli._realtime_factor_problem(parse()) is None  # the default, lockstep
    assert "realtime only" in cli._realtime_factor_problem(parse("--realtime-factor", "0.5"))
    for bad in ("0.05", "5"):
        assert "outside" in cli._realtime_factor_problem(parse("--mode", "realtime", "--realtime-factor", bad))


def test_the_engine_reaches_the_bridge():
    from go2_bringup import cli

    for argv, engine in (([], "mujoco"), (["--engine", "pybullet"], "pybullet")):
        args = cli.parse_args(["--controller", "mpc_pd", *argv])
        args.sched = "none"
        bridge = next(s for s in cli._node_specs(args, "mpc_pd") if s.name == "bridge")
        assert bridge.params["engine"] == engine


def test_bad_realtime_factor_exits_2_before_anything_starts(capsys):
    from go2_bringup import cli

    assert cli._bringup(["--mode", "realtime", "--realtime-factor", "9"], cli._StopRequest()) == 2
    assert "--realtime-factor: 9 is outside [0.1, 4]" in capsys.readouterr().err


@pytest.mark.parametrize("argv, fragment", [
    (["--cmd-vel", "0.5", "nan", "0"], "argument --cmd-vel: 'nan' is not a finite number"),
    (["--cmd-vel", "inf", "0", "0"], "argument --cmd-vel: 'inf' is not a finite number"),
    (["--cmd-vel", "0.5", "x", "0"], "argument --cmd-vel: 'x' is not a number"),
    (["--duration", "nan"], "argument --duration: 'nan' is not a finite number"),
    (["--duration", "0"], "argument --duration: '0' must be > 0"),
    (["--duration", "-3"], "argument --duration: '-3' must be > 0"),
    (["--realtime-factor", "nan"], "argument --realtime-factor: 'nan' is not a finite number"),
    (["--realtime-factor", "-1"], "argument --realtime-factor: '-1' must be > 0"),
    (["--start-timeout", "0"], "argument --start-timeout: '0' must be > 0"),
    (["--start-timeout", "inf"], "argument --start-timeout: 'inf' is not a finite number"),
    (["--seed", "-1"], "argument --seed: '-1' must be in [0, 2**32)"),
    (["--seed", "1.5"], "argument --seed: '1.5' is not an integer"),
    (["--seed", str(2**32)], "must be in [0, 2**32)"),
    (["--mode", "fast"], "argument --mode: invalid choice: 'fast'"),
])
def test_a_bad_option_exits_2_naming_the_value(argv, fragment, capsys):
    from go2_bringup.cli import build_parser

    with pytest.raises(SystemExit) as err:
        build_parser().parse_args(argv)
    assert err.value.code == 2
    assert fragment in capsys.readouterr().err


@pytest.mark.parametrize("cmd_vel, fragment", [
    ((3.5, 0.0, 0.0), "VX = 3.5 is outside [-3, 3]"),
    ((0.0, -3.2, 0.0), "VY = -3.2 is outside [-3, 3]"),
    ((0.0, 0.0, 5.0), "WZ = 5 is outside [-4, 4]"),
])
def test_a_cmd_vel_beyond_the_robot_is_refused(cmd_vel, fragment):
    from go2_bringup.cli import cmd_vel_problem

    assert fragment in cmd_vel_problem(cmd_vel)
    assert cmd_vel_problem((0.5, 0.0, 0.0)) is None and cmd_vel_problem((-3.0, 3.0, -4.0)) is None


@pytest.mark.parametrize("argv, fragment", [
    (["--cmd-vel", "0.5", "nan", "0"], "'nan' is not a finite number"),
    (["--cmd-vel", "9", "0", "0"], "--cmd-vel: VX = 9 is outside"),
    (["--scenario", "push:fx=nan"], "bad --scenario"),
    (["--viewer"], "--viewer needs a display (DISPLAY is not set)"),
    (["--namespace", "/go-2"], "--namespace: invalid ROS namespace"),
    (["--engine", "pybullet", "--viewer"], "--engine pybullet cannot do --viewer (MuJoCo's live viewer)"),
    (["--engine", "pybullet", "--render", "x.mp4"],
     "--engine pybullet cannot do --render (MuJoCo's offscreen renderer): use --engine mujoco"),
    (["--engine", "bullet"], "argument --engine: invalid choice: 'bullet'"),
    (["--robot", "go2", "--network-interface", "lo", "--engine", "pybullet"], "--engine: simulation only"),
])
def test_bringup_main_exits_2_before_starting_anything(argv, fragment, capsys, monkeypatch):
    from go2_bringup.cli import main

    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)

    with pytest.raises(SystemExit) as err:  # argparse's own exit
        code = main(argv)
        raise SystemExit(code)
    assert err.value.code == 2
    assert fragment in capsys.readouterr().err


def test_ccmpc_params_files_are_checked_and_reach_the_ccmpc_node(tmp_path):
    from pathlib import Path

    from go2_bringup import cli

    ablation = Path(__file__).resolve().parents[3] / "src/ccmpc_node/config/ablations/original_ccmpc.yaml"
    assert cli.ccmpc_params_problem(ablation) is None
    assert "is not a file" in cli.ccmpc_params_problem(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("/**/ccmpc:\n  ros__parameters:\n    mpc:\n      friction_coefficient: -1.0\n")
    assert "friction_coefficient must be > 0" in cli.ccmpc_params_problem(bad)
    typo = tmp_path / "typo.yaml"
    typo.write_text("/go2/ccmpc:\n  ros__parameters:\n    mpc:\n      frction: 0.5\n")
    assert "frction" in cli.ccmpc_params_problem(typo)
    # A key ROS would not apply to the namespaced node is refused, not silently ignored.
    unmatched = tmp_path / "unmatched.yaml"
    unmatched.write_text("ccmpc:\n  ros__parameters:\n    mpc:\n      friction_coefficient: 0.3\n")
    problem = cli.ccmpc_params_problem(unmatched)
    assert "no entry for node /go2/ccmpc" in problem and "/**/ccmpc" in problem
    assert cli.ccmpc_params_problem(unmatched, namespace="/") is None
    args = cli.parse_args(["--controller", "mpc_pd", "--ccmpc-params", str(ablation)])
    args.sched = "none"
    ccmpc = next(s for s in cli._node_specs(args, "mpc_pd") if s.name == "ccmpc")
    assert ccmpc.extra_params_files == (ablation.resolve(),)
    assert cli._bringup(["--ccmpc-params", str(bad)], cli._StopRequest()) == 2


def test_a_policy_file_is_checked_without_torch_and_reaches_the_policy_node(tmp_path):
    """``--policy``: a TorchScript zip whose policy_meta.json names the controller's method."""
    import json
    import zipfile

    from go2_bringup import cli

    def fake_export(path, meta):  # the layout torch.jit.save writes (archive/extra/...)
        with zipfile.ZipFile(path, "w") as z:
            z.writestr("policy/extra/policy_meta.json", json.dumps(meta))
            z.writestr("policy/data.pkl", b"")
        return path

    ours = fake_export(tmp_path / "ours.pt", {"method": "ours"})
    assert cli.policy_file_problem(ours, "ours") is None
    assert "is a 'ours' policy, not 'baseline'" in cli.policy_file_problem(ours, "baseline")
    assert "runs no policy" in cli.policy_file_problem(ours, "mpc_pd")
    assert "is not a file" in cli.policy_file_problem(tmp_path / "none.pt", "ours")
    (tmp_path / "text.pt").write_text("not a zip")
    assert "not an exported policy" in cli.policy_file_problem(tmp_path / "text.pt", "ours")
    bare = tmp_path / "bare.pt"
    with zipfile.ZipFile(bare, "w") as z:
        z.writestr("policy/data.pkl", b"")
    assert "has no policy_meta.json" in cli.policy_file_problem(bare, "ours")
    args = cli.parse_args(["--controller", "ours", "--policy", str(ours)])
    args.sched = "none"
    policy = next(s for s in cli._node_specs(args, "ours") if s.name == "policy")
    assert policy.params["policy_path"] == str(ours.resolve())
    estimator = next(s for s in cli._node_specs(args, "ours") if s.name == "estimator")
    assert estimator.params["llc.ours_velocity_reference"] is False  # the paper's LLC
    vff = fake_export(tmp_path / "vff.pt", {"method": "ours", "velocity_feedforward": True})
    args = cli.parse_args(["--controller", "ours", "--policy", str(vff)])
    estimator = next(s for s in cli._node_specs(args, "ours") if s.name == "estimator")
    assert estimator.params["llc.ours_velocity_reference"] is True  # the LLC the policy was trained with
    assert cli._bringup(["--controller", "baseline", "--policy", str(ours)], cli._StopRequest()) == 2


def test_an_ablation_reaches_every_trial_of_a_protocol():
    import dataclasses

    from go2_bringup.experiments import protocols as P

    settings = dataclasses.replace(P.ProtocolSettings.reduced(), ccmpc_params="/x/original_ccmpc.yaml")
    specs = [spec for e in P.EXPERIMENTS for chain in P.chains_for(e, ["ours"], 1, 0, settings)
             for stage in chain for spec in stage]
    assert specs and all(s.ccmpc_params == "/x/original_ccmpc.yaml" for s in specs)
    args = specs[0].bringup_args()
    assert args[args.index("--ccmpc-params") + 1] == "/x/original_ccmpc.yaml"


def test_the_foxglove_option_takes_a_port_and_adds_the_bridge_node(capsys):
    from go2_bringup import cli

    p = cli.build_parser()
    assert p.parse_args([]).foxglove is None and p.parse_args(["--foxglove"]).foxglove == 8765
    args = cli.parse_args(["--controller", "mpc_pd", "--foxglove", "9000"])
    fox = [s for s in cli._node_specs(args, "mpc_pd") if s.name == "foxglove"]
    assert len(fox) == 1 and fox[0].params == {"port": 9000} and fox[0].executable == "foxglove_bridge"
    assert not [s for s in cli._node_specs(cli.parse_args(["--controller", "mpc_pd"]), "mpc_pd") if s.name == "foxglove"]
    for bad, fragment in (("80", "must be in [1024, 65535]"), ("x", "is not an integer")):
        with pytest.raises(SystemExit) as err:
            p.parse_args(["--foxglove", bad])
        assert err.value.code == 2 and fragment in capsys.readouterr().err


def test_robot_mode_options_are_checked_and_shape_the_nodes(monkeypatch):
    from go2_bringup import cli

    for argv, fragment in ((["--robot", "go2"], "needs --network-interface"),
                           (["--robot", "go2", "--network-interface", "lo", "--scenario", "push:fx=10,t=1"],
                            "--scenario: simulation only"),
                           (["--robot", "go2", "--network-interface", "lo", "--mode", "lockstep"], "realtime"),
                           (["--robot", "go2", "--network-interface", "no_such_if0"], "no network interface"),
                           (["--bridge-interface", "unitree", "--realtime-factor", "0.7"], "1x"),
                           (["--network-interface", "lo"], "only with --robot go2")):
        with pytest.raises(cli.OptionError, match=fragment):
            cli.parse_args(argv)
    robot = cli.parse_args(["--controller", "mpc_pd", "--robot", "go2", "--network-interface", "lo"])
    assert robot.mode == "realtime" and robot.domain_id == 0 and robot.autostart is False
    specs = {s.name: s for s in cli._node_specs(robot, "mpc_pd")}
    assert "bridge" not in specs  # the robot is the bridge
    estimator = specs["estimator"].params
    assert estimator["interface"] == "unitree" and estimator["safety.auto_stand_up"] is False
    sim = cli.parse_args(["--controller", "mpc_pd"])
    assert sim.mode == "lockstep" and sim.autostart is True
    sim_specs = {s.name: s for s in cli._node_specs(sim, "mpc_pd")}
    assert sim_specs["bridge"].params["interface"] == "go2"
    assert sim_specs["estimator"].params["safety.auto_stand_up"] is True
    unitree = cli.parse_args(["--controller", "mpc_pd", "--bridge-interface", "unitree"])
    assert unitree.mode == "realtime" and unitree.network_interface == "lo"
    unitree_specs = {s.name: s for s in cli._node_specs(unitree, "mpc_pd")}
    assert unitree_specs["bridge"].params["interface"] == "unitree"
    # bringup sequences the LLC itself against the Go2's interface (AutoStart)
    assert unitree_specs["estimator"].params["safety.auto_stand_up"] is False


def test_on_a_robot_the_llc_compensates_the_robots_joint_damping_not_the_models():
    from go2_bringup import cli
    from go2_common.constants import ROBOT_JOINT_DAMPING

    def estimator_params(argv):
        args = cli.parse_args(["--controller", "mpc_pd", *argv])
        args.sched = "none"
        return next(s for s in cli._node_specs(args, "mpc_pd") if s.name == "estimator").params

    robot = estimator_params(["--robot", "go2", "--network-interface", "lo"])
    assert robot["llc.mpc_pd_damping_compensation"] == ROBOT_JOINT_DAMPING == 0.1
    # Simulation, also behind the Go2's interface: the model's damping (2), the LLC's default.
    for argv in ([], ["--bridge-interface", "unitree"]):
        assert "llc.mpc_pd_damping_compensation" not in estimator_params(argv)


def test_joint_damping_sets_the_simulated_robot_and_the_llcs_compensation_alike():
    from go2_bringup import cli

    args = cli.parse_args(["--controller", "mpc_pd", "--joint-damping", "0.1"])
    args.sched = "none"
    specs = {s.name: s for s in cli._node_specs(args, "mpc_pd")}
    assert specs["bridge"].params["joint_damping"] == 0.1
    assert specs["estimator"].params["llc.mpc_pd_damping_compensation"] == 0.1
    default = cli.parse_args(["--controller", "mpc_pd"])
    default.sched = "none"
    assert "joint_damping" not in {s.name: s for s in cli._node_specs(default, "mpc_pd")}["bridge"].params
    # Simulation only: a real robot has the damping it has.
    with pytest.raises(cli.OptionError, match="--joint-damping: simulation only"):
        cli.parse_args(["--controller", "mpc_pd", "--robot", "go2", "--network-interface", "lo",
                        "--joint-damping", "0.1"])
