"""``python3 scripts/bringup.py``: start the stack, run it, say what happened.

Nodes run as separate processes (bridge, estimator + LLC, CCMPC, and the policy
when the controller needs one), each with its YAML parameters from
``src/<package>/config/`` plus the overrides this command derives from its
options.  Logs are streamed with ``[node]`` prefixes and kept under
``runs/<time>/logs``; Ctrl-C or the end of ``--duration`` stops everything.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.signals import SignalHandlerOptions

from go2_common import names
from go2_common.constants import ROBOT_JOINT_DAMPING
from go2_common.controllers import CONTROLLERS, spec as controller_spec
from go2_common.scenario import ScenarioError, parse_scenario
from go2_common.timing import MODES, TimingPolicy
from go2_bringup.cpu_usage import CpuUsage
from go2_bringup.launcher import LaunchError, NodeSpec, ProcessGroup
from go2_bringup.monitor import RunMonitor
from go2_bringup.summary import describe, fall_time, summarize
from go2_tools.dds_teardown import TEARDOWN_TIMEOUT_S, finish_within
from go2_tools.foxglove_bridge import DEFAULT_PORT as FOXGLOVE_DEFAULT_PORT
from sim_bridge_node.engines import ENGINES, PYBULLET_CANNOT

#: Node name (as in ``ros2 node list``) of each process, for the start-up wait.
NODE_NAMES = {"bridge": "sim_bridge", "estimator": "state_estimator", "ccmpc": "ccmpc",
              "policy": "policy", "robot_state": "robot_state_publisher", "foxglove": "foxglove_bridge",
              "diagnostics": "diagnostic_aggregator"}
#: The topic each node starts publishing once its set-up (model, MPC, policy) is done:
#: a node counts as up when it has a publisher there, not merely a name in the graph.
READY_TOPICS = {"bridge": names.LOWSTATE, "estimator": names.LOWCMD, "ccmpc": names.MPC_OUTPUT,
                "policy": names.POLICY_ACTION, "robot_state": names.ROBOT_DESCRIPTION,
                "diagnostics": names.DIAGNOSTICS_AGG,
                "foxglove": None}  # publishes nothing: up once its node is in the graph
#: After a fall the run goes on this long (sim time) so the recording shows it, s.
AFTER_FALL_S = 1.0
#: ``--sched nice`` / ``fifo``: niceness per process.  The 500 Hz loop that must answer
#: every tick within 2 ms (bridge physics, estimator + LLC) first, then the MPC (two
#: ticks of latency budget) and the policy (50 Hz); the bringup's own monitor and the
#: bag recorder only observe, so they yield.
#: The nodes ``--compose`` can put together in a process (go2_bringup.container.NODE_CLASSES).
COMPOSABLE = ("bridge", "estimator", "ccmpc", "policy")
PROCESS_NICE = {"bridge": -10, "estimator": -10, "ccmpc": -5, "policy": -5, "recorder": 5}
MONITOR_NICE = 5
#: ``--sched fifo``: SCHED_FIFO priority per node, in the same order
#: (go2_common.realtime); the monitor stays a normal process.  The
#: bridge stands in for the robot, whose motor loop nothing may delay.  The MPC is
#: above the policy: its ~1 ms cycle repeats every 2 ms tick, while the 50 Hz policy
#: has 20 ms; the other way round the policy's inference made 32 % of the MPC outputs
#: late (20 s realtime run, ours), against 1.9 % in this order.  Lockstep runs are
#: the same either way (deterministic), only faster: the critical path bridge ->
#: estimator -> bridge does not wait behind the MPC and the monitor (real-time
#: factor 1.21 against 0.87 without FIFO, 20 s, ours, on the 2-core development VM).
FIFO_PRIORITY = {"bridge": 80, "estimator": 70, "ccmpc": 60, "policy": 50}
#: Realtime: the bag recorder runs below them all but above normal processes (as a
#: normal process it fell behind); the monitor stays a normal process, as every FIFO
#: task counts towards the kernel's RT throttling (95 % of the CPU), which, once hit,
#: stalled the MPC for tens of ms (seen: "MPC output stale").
RECORDER_FIFO_PRIORITY = 40
#: Lockstep: the observers (recorder, monitor) run *above* the stack instead.  A
#: lockstep stack under SCHED_FIFO keeps both cores busy, and an observer below it
#: fell up to ~0.5 s behind, so that a publisher's reliable 20-message history
#: overwrote samples it had not taken yet (a reduced trial counted 450 MPC outputs a
#: second instead of 500) and the end of a run was lost when the bridge exited.
#: Their work is small; above the stack they never lag, and lockstep results do not
#: depend on timing.
OBSERVER_FIFO_PRIORITY_LOCKSTEP = 85


def _repo_root() -> Path:
    """The checkout (set by scripts/project_env.py); runs/ and trained policies live there."""
    root = os.environ.get("GO2_REPO_ROOT")
    return Path(root) if root else Path.cwd()


def _config_file(package: str) -> Path:
    """The installed default parameter file of a node package (share/<pkg>/config/<pkg>.yaml)."""
    from ament_index_python.packages import get_package_share_directory  # noqa: PLC0415

    return Path(get_package_share_directory(package)) / "config" / f"{package}.yaml"


def trained_policy(controller: str) -> Path | None:
    """The exported policy of ``controller`` if one has been trained and committed."""
    path = _repo_root() / "src" / "policy_node" / "policies" / controller / "policy.pt"
    return path if path.exists() else None


def default_controller() -> str:
    return "ours" if trained_policy("ours") else "mpc_pd"


#: Largest |command| bringup accepts: (vx, vy) m/s, wz rad/s.  Beyond the Go2's top speed
#: (about 3.7 m/s) a command is a typo; the policy clamps it further to its training grid.
CMD_VEL_LIMITS = (3.0, 3.0, 4.0)


def _number(kind: str):
    """An argparse ``type`` for a finite float: ``any``, ``positive`` (> 0) or
    ``non_negative`` (>= 0).  argparse turns the ValueError into exit 2 naming the option."""
    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
        if kind == "positive" and value <= 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
        if kind == "non_negative" and value < 0:
            raise argparse.ArgumentTypeError(f"{text!r} must be >= 0")
        return value
    parse.__name__ = f"{kind} number"
    return parse


def _integer(low: int, high: int, shown: str | None = None):
    """An argparse ``type`` for an integer in [low, high] (``shown``: the range as the
    error message writes it).  argparse turns the error into exit 2 naming the option."""
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{text!r} must be in {shown or f'[{low}, {high}]'}")
        return value
    parse.__name__ = "integer"
    return parse


#: A seed (numpy's range), a TCP port above the privileged ones, a DDS domain id.
_seed = _integer(0, 2**32 - 1, "[0, 2**32)")
_port = _integer(1024, 65535)
_domain_id = _integer(0, 232)


def cmd_vel_problem(cmd_vel) -> str | None:
    """Why ``--cmd-vel`` is out of range, or None."""
    for name, value, limit in zip(("VX", "VY", "WZ"), cmd_vel, CMD_VEL_LIMITS):
        if abs(value) > limit:
            return f"{name} = {value:g} is outside [-{limit:g}, {limit:g}]"
    return None


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="bringup.py", description=__doc__.splitlines()[0])
    p.add_argument("--controller", choices=CONTROLLERS, default=None,
                   help="ours (policy + MPC feed-forward), baseline, baseline_dr (policy only), "
                        "mpc_pd (MPC alone, a = q_ref). Default: ours once trained policies "
                        "exist, else mpc_pd")
    p.add_argument("--cmd-vel", nargs=3, type=_number("any"), default=(0.5, 0.0, 0.0),
                   metavar=("VX", "VY", "WZ"), help="velocity command, body frame (m/s, m/s, rad/s)")
    p.add_argument("--duration", type=_number("positive"), default=20.0, metavar="SECONDS", help="sim time")
    p.add_argument("--mode", choices=MODES, default=None,
                   help="lockstep (the default in simulation: deterministic, as fast as the stack "
                        "answers) or realtime (paced by the wall clock; always on a robot)")
    p.add_argument("--realtime-factor", type=_number("positive"), default=1.0, metavar="F",
                   help="realtime mode: sim time runs at F x wall-clock speed (the bridge's "
                        "realtime_factor; every deadline is in 2 ms ticks, so it stretches "
                        "with 1/F). Below 1 for a machine too slow for 500 Hz: on the 2-core "
                        "VM in a slow phase, 0.7 kept the deadlines where 1.0 did not")
    p.add_argument("--scenario", action="append", default=[], metavar="SPEC",
                   help="flat; push:fx=..,fy=..,t=..,dur=..; payload:kg=..,y=..; uneven:h=..,seed=..; "
                        "slope:deg=..; friction:mu=.. (join with + or repeat the option)")
    p.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                   help="the bridge's physics engine: mujoco (the MJCF) or pybullet (the URDF "
                        "generated from it; no --viewer, --render: docs/pybullet.md)")
    p.add_argument("--seed", type=_seed, default=0,
                   help="seed of the bridge's sensor noise (and of uneven terrain without its own)")
    p.add_argument("--joint-damping", type=_number("non_negative"), default=None, metavar="NMS_PER_RAD",
                   help="simulate leg joints with this viscous damping, N m s/rad, and let the LLC "
                        "compensate it (a robot whose damping is known): 0.1 is Unitree's model, "
                        "default the simulation model's 2. The scenario motors:damping=.. instead "
                        "changes the robot alone, unknown to the LLC")
    p.add_argument("--sensor-noise", action="store_true",
                   help="Gaussian noise on joint encoders, gyro and accelerometer (the bridge's "
                        "*_noise_std parameters), drawn from --seed; off: exact readings")
    p.add_argument("--record", metavar="DIR", default=None, help="record a rosbag2 (mcap) to DIR")
    p.add_argument("--record-topics", metavar="T1,T2", default=None,
                   help="with --record: only these topics (default: every topic); the recorder is "
                        "one of the busiest processes, so a short list makes long runs faster")
    p.add_argument("--render", metavar="FILE.mp4", default=None, help="offscreen video of the run")
    p.add_argument("--viewer", action="store_true",
                   help="show the simulation live in MuJoCo's viewer (a window: needs a display; "
                        "on a machine without one, xvfb-run -a python3 scripts/bringup.py --viewer)")
    p.add_argument("--summary", metavar="FILE.json", default=None, help="write the run summary")
    p.add_argument("--setup-only", action="store_true", help="only set up the environment")
    p.add_argument("--sched", choices=("fifo", "nice", "none"), default=None,
                   help="process scheduling: fifo runs the bridge, estimator/LLC, MPC and policy "
                        "under SCHED_FIFO once started (needs root or CAP_SYS_NICE, else they fall "
                        "back to normal priority with a warning); nice only sets niceness; none: "
                        "neither. Default: fifo where permitted (root or an RTPRIO rlimit), "
                        "else none")
    p.add_argument("--cpu-affinity", choices=("auto", "none"), default="auto",
                   help="realtime mode: auto pins the MPC to a CPU of its own and the bridge and "
                        "the estimator/LLC to another (the policy to a third where there is one; "
                        "needs 2 CPUs, else nothing is pinned); none leaves placement to the "
                        "kernel. Lockstep never pins. Default: auto")
    p.add_argument("--compose", metavar="GROUPS", type=compose_groups, default=None,
                   help="run nodes as threads of one process (a node container), e.g. "
                        "bridge+estimator; several groups comma-separated; none: a process per "
                        "node. Composable: " + ", ".join(COMPOSABLE) + ". Default: bridge+estimator "
                        "in simulation with the ROS interface, else none")
    p.add_argument("--ccmpc-params", metavar="FILE.yaml", default=None,
                   help="CCMPC parameters over its defaults (ros__parameters of node ccmpc), e.g. "
                        "src/ccmpc_node/config/ablations/original_ccmpc.yaml; the policies were "
                        "trained on the default CCMPC's reference dataset")
    p.add_argument("--policy", metavar="FILE.pt", default=None,
                   help="run this exported policy instead of the committed one of --controller "
                        "(e.g. a checkpoint exported with scripts/export_policy.py); its method "
                        "must be the controller's")
    p.add_argument("--foxglove", metavar="PORT", nargs="?", type=_port, const=FOXGLOVE_DEFAULT_PORT,
                   default=None,
                   help=f"serve the live view on a Foxglove WebSocket server (default port {FOXGLOVE_DEFAULT_PORT}): "
                        "model, /tf, /joint_states, MPC markers, odometry, command, status")
    p.add_argument("--start-timeout", type=_number("positive"), default=60.0,
                   help="wall seconds to wait for each node to come up")
    p.add_argument("--namespace", metavar="NS", default=names.DEFAULT_NAMESPACE,
                   help=f"ROS namespace of the stack's nodes, topics and services (default "
                        f"{names.DEFAULT_NAMESPACE}; / for none). Against the Go2's interface "
                        "lowcmd and lowstate are remapped to the robot's /lowcmd and /lowstate. "
                        "/tf, /tf_static, /joint_states, /robot_description, /diagnostics and "
                        "/clock stay global (docs/architecture.md, Names)")
    robot = p.add_argument_group("robot mode (docs/robot.md)")
    robot.add_argument("--robot", choices=("sim", "go2"), default="sim",
                       help="sim: the MuJoCo bridge (default); go2: a Go2 (or Unitree's simulator) "
                            "over its own DDS interface, unitree_sdk2's rt/lowstate and rt/lowcmd: no "
                            "bridge, no /clock, realtime on this machine's clock, figures from the "
                            "estimator")
    robot.add_argument("--network-interface", metavar="IFACE", default=None,
                       help="the interface the robot is on (e.g. enp3s0; lo for a simulator on this "
                            "machine): DDS runs on it only. Needed with --robot go2")
    robot.add_argument("--domain-id", type=_domain_id, default=None, metavar="N",
                       help="DDS domain of the run (ROS_DOMAIN_ID). The Go2 uses 0 (the default with "
                            "--robot go2), Unitree's simulator 1")
    robot.add_argument("--autostart", action=argparse.BooleanOptionalAction, default=None,
                       help="stand up and start walking by itself. Default: on in simulation, off with "
                            "--robot go2, where the LLC starts damped and waits for the operator "
                            "(ros2 service call /go2/state_estimator/stand_up std_srvs/srv/Trigger, then "
                            "start_locomotion; or scripts/teleop.py)")
    robot.add_argument("--lowstate-timeout-ms", type=_number("positive"), default=None, metavar="MS",
                       help="robot interface: the LLC damps after this long without a LowState (its "
                            "watchdog; default 20 ms, the robot's 500 Hz with margin). Unitree's Python "
                            "simulator sends 200 Hz from a Python thread, with gaps of 40+ ms on a "
                            "loaded machine: 100 there")
    robot.add_argument("--bridge-interface", choices=("go2", "unitree"), default="go2",
                       help="simulation: the interface the bridge speaks. unitree: the Go2's own "
                            "(as Unitree's simulator), and the stack runs as in robot mode against "
                            "it (realtime, on lo unless --network-interface, figures from the "
                            "estimator)")
    return p


class OptionError(ValueError):
    """A combination of bringup options that cannot run (exit 2, with the reason)."""


def parse_args(argv: list[str]):
    """``argv`` parsed, with the defaults that depend on other options filled in (mode,
    autostart, robot interface and domain); raises OptionError."""
    args = build_parser().parse_args(argv)
    try:
        args.namespace = names.normalize_namespace(args.namespace)
    except ValueError as exc:
        raise OptionError(f"--namespace: {exc}") from None
    problem = resolve_robot_options(args)
    if problem:
        raise OptionError(problem)
    if args.compose is None:
        args.compose = default_compose(args)
    return args


def default_compose(args) -> tuple[tuple[str, ...], ...]:
    """``--compose``'s default: the bridge and the estimator/LLC in one process in simulation
    with the ROS interface (their chain runs one node after the other anyway, and a message
    within a process costs a fraction of one between processes: docs/realtime.md); else none
    (a robot has no bridge; in unitree mode the bridge plays the robot on its own DDS)."""
    if args.robot == "sim" and not robot_interface(args):
        return (("bridge", "estimator"),)
    return ()


def robot_interface(args) -> bool:
    """Whether the stack talks unitree_sdk2's interface (a Go2, or the bridge in unitree mode)."""
    return args.robot == "go2" or args.bridge_interface == "unitree"


#: Options that only mean something in simulation (with their default values).
SIMULATION_ONLY = {"scenario": [], "render": None, "sensor_noise": False, "realtime_factor": 1.0, "seed": 0,
                   "viewer": False, "joint_damping": None, "engine": ENGINES[0]}


def resolve_robot_options(args) -> str | None:
    """Fill in the defaults that depend on ``--robot`` / ``--bridge-interface`` (mode,
    autostart, interface, domain); return why the combination cannot run, or None."""
    on_robot = args.robot == "go2"
    if on_robot:
        used = [f"--{name.replace('_', '-')}" for name, default in SIMULATION_ONLY.items()
                if getattr(args, name) != default]
        if used:
            return f"{', '.join(used)}: simulation only (not with --robot go2)"
        if args.bridge_interface != "go2":
            return "--bridge-interface: simulation only (a robot speaks its own interface)"
        if args.network_interface is None:
            return "--robot go2 needs --network-interface (the interface the robot is on, e.g. enp3s0)"
        if args.domain_id is None:
            args.domain_id = 0
    if robot_interface(args):
        if args.realtime_factor != 1.0:
            return ("--realtime-factor: the Go2's interface runs on this machine's clock (its "
                    "stamps), at 1x")
        if args.mode == "lockstep":
            return ("lockstep needs the simulation's ticks; the Go2's interface runs in realtime "
                    "(leave --mode out)")
        args.mode = "realtime"
        if args.network_interface is None:
            args.network_interface = "lo"
    elif args.network_interface is not None or args.lowstate_timeout_ms is not None:
        return ("--network-interface, --lowstate-timeout-ms: only with --robot go2 or "
                "--bridge-interface unitree")
    if args.engine == "pybullet":
        given = {"--render": args.render, "--viewer": args.viewer}
        used = [f"{option} ({needs})" for _, option, needs in PYBULLET_CANNOT if given[option]]
        if used:
            return f"--engine pybullet cannot do {', '.join(used)}: use --engine mujoco"
    args.mode = args.mode or "lockstep"
    if args.autostart is None:
        args.autostart = not on_robot
    if args.network_interface is not None:
        from go2_common.robot_network import NetworkInterfaceError, interface_ipv4  # noqa: PLC0415

        try:
            interface_ipv4(args.network_interface)
        except NetworkInterfaceError as exc:
            return str(exc)
    return None


#: --realtime-factor range: slower than 0.1x is no realtime test; faster than 4x, no machine.
REALTIME_FACTOR_RANGE = (0.1, 4.0)


def _realtime_factor_problem(args) -> str | None:
    """Why ``--realtime-factor`` cannot be used as given, or None."""
    low, high = REALTIME_FACTOR_RANGE
    if not low <= args.realtime_factor <= high:
        return f"{args.realtime_factor:g} is outside [{low:g}, {high:g}]"
    if not TimingPolicy(args.mode).paced_by_wall_clock and args.realtime_factor != 1.0:
        return "applies to --mode realtime only (lockstep runs as fast as the stack answers)"
    return None


def _node_specs(args, controller: str) -> list[NodeSpec]:
    scenario_spec = "+".join(args.scenario) or "flat"
    # use_sim_time False: the control nodes take every time they use from their input
    # messages' stamps (sim time here, the robot's clock on the robot) and never read their
    # ROS clock, so they need no /clock subscription: 100 Hz x 3 nodes of DDS deliveries
    # (~0.25 ms of CPU per 2 ms tick over the stack, docs/performance.md).
    common = {"mode": args.mode, "use_sim_time": False}
    spec = controller_spec(controller)
    # In simulation the LLC sequences itself (stand-up, then locomotion).  Against the Go2's
    # interface it waits for the operator's services: with --autostart bringup calls them,
    # once every node is up (a stand-up during the others' start-up load was cut short by
    # the LowState watchdog on the 2-core machine).
    auto = bool(args.autostart) and not robot_interface(args)
    llc = {"llc.controller": spec.variant, "safety.auto_stand_up": auto, "safety.auto_locomotion": auto}
    if args.robot == "go2":
        # The robot's joints, not the simulation model's (go2_common.constants).
        llc["llc.mpc_pd_damping_compensation"] = ROBOT_JOINT_DAMPING
    elif args.joint_damping is not None:
        llc["llc.mpc_pd_damping_compensation"] = float(args.joint_damping)
    if robot_interface(args):
        llc["interface"] = "unitree"
        if args.lowstate_timeout_ms is not None:
            llc["lowstate_watchdog_s"] = llc["safety.max_lowstate_age_s"] = args.lowstate_timeout_ms / 1e3
    policy = None
    if spec.needs_policy:
        policy = Path(args.policy).resolve() if args.policy else trained_policy(spec.variant)
        if policy is None:
            raise LaunchError(f"no trained policy for {controller!r} "
                              f"(expected src/policy_node/policies/{spec.variant}/policy.pt); "
                              "train one with scripts/train_policy.py or use --controller mpc_pd")
        # The LLC law the policy was trained with (policy_node/env.py: velocity_feedforward).
        try:
            meta = policy_metadata(policy)
        except PolicyFileError as exc:
            raise LaunchError(str(exc)) from None
        llc["llc.ours_velocity_reference"] = bool(meta.get("velocity_feedforward", False))
    specs = [
        NodeSpec("estimator", "state_estimator_node", "state_estimator_node",
                 _config_file("state_estimator_node"),
                 {**common, **llc}),
        NodeSpec("ccmpc", "ccmpc_node", "ccmpc_node", _config_file("ccmpc_node"),
                 extra_params_files=(Path(args.ccmpc_params).resolve(),) if args.ccmpc_params else (),
                 params={**common, **dict(spec.ccmpc_overrides), "cmd_vel": list(args.cmd_vel)}),
    ]
    if policy is not None:
        specs.append(NodeSpec("policy", "policy_node", "policy_node",
                              _config_file("policy_node"),
                              {**common, "policy_path": str(policy)}))
    # The robot model and the legs' frames for RViz / Foxglove (a normal-priority observer).
    specs.append(NodeSpec("robot_state", "go2_tools", "robot_state_publisher"))
    # /diagnostics_agg: every node's status, STALE once a node stops reporting (an observer).
    specs.append(NodeSpec("diagnostics", "go2_tools", "diagnostic_aggregator"))
    if args.foxglove:
        specs.append(NodeSpec("foxglove", "go2_tools", "foxglove_bridge", params={"port": args.foxglove}))
    if args.robot == "sim":
        bridge_params = {"engine": args.engine, "mode": args.mode, "duration_s": float(args.duration),
                         "scenario": scenario_spec, "seed": args.seed, "sensor_noise": bool(args.sensor_noise),
                         "realtime_factor": float(args.realtime_factor), "interface": args.bridge_interface}
        if args.joint_damping is not None:
            bridge_params["joint_damping"] = float(args.joint_damping)
        if args.render:
            bridge_params["render_path"] = str(Path(args.render).resolve())
        if args.viewer:
            bridge_params["viewer"] = True
        specs.append(NodeSpec("bridge", "sim_bridge_node", "sim_bridge_node",
                              _config_file("sim_bridge_node"), bridge_params))
    placement = (cpu_plan(sorted(os.sched_getaffinity(0)))
                 if TimingPolicy(args.mode).paced_by_wall_clock and args.cpu_affinity == "auto"
                 and hasattr(os, "sched_getaffinity")
                 else {})
    for spec in specs:
        spec.namespace = args.namespace
        spec.remaps = remaps_of(args, spec.name)
        if args.sched in ("fifo", "nice"):
            spec.nice = PROCESS_NICE.get(spec.name, 0)
        if args.sched == "fifo" and not (args.viewer and spec.name == "bridge"):
            # (With --viewer the bridge's threads include the viewer's renderer -- software
            # GL on a machine without a GPU -- which under SCHED_FIFO took both cores: rtf 0.08.)
            spec.rt_priority = FIFO_PRIORITY.get(spec.name)
        spec.cpus = placement.get(spec.name)
    return specs


def compose_groups(text: str) -> tuple[tuple[str, ...], ...]:
    """``--compose``'s value: "bridge+estimator,ccmpc+policy" -> the groups; "none" or "" -> ().
    Each group has two or more COMPOSABLE names, and a name is in one group at most."""
    if text.strip() in ("", "none"):
        return ()
    groups, seen = [], set()
    for part in text.split(","):
        members = tuple(m.strip() for m in part.split("+"))
        unknown = [m for m in members if m not in COMPOSABLE]
        if unknown:
            raise argparse.ArgumentTypeError(f"cannot compose {', '.join(unknown)} (composable: "
                                             f"{', '.join(COMPOSABLE)})")
        if len(members) < 2:
            raise argparse.ArgumentTypeError(f"a group needs two nodes or more, e.g. bridge+estimator: {part!r}")
        twice = (seen & set(members)) | {m for m in members if members.count(m) > 1}
        if twice:
            raise argparse.ArgumentTypeError(f"{', '.join(sorted(twice))} in more than one group")
        seen |= set(members)
        groups.append(members)
    return tuple(groups)


def launch_units(specs: list[NodeSpec], groups: tuple[tuple[str, ...], ...]) -> list[list[NodeSpec]]:
    """The processes to start: a list of specs per process, in the order of ``specs``
    (a group at the place of its first node); a group's node that this run does not have
    (the policy of ``mpc_pd``, the bridge on a robot) is left out of it."""
    by_name = {spec.name: spec for spec in specs}
    group_of = {name: group for group in groups for name in group}
    units, placed = [], set()
    for spec in specs:
        if spec.name in placed:
            continue
        members = [by_name[n] for n in group_of.get(spec.name, (spec.name,)) if n in by_name]
        placed |= {m.name for m in members}
        units.append(members)
    return units


def remaps_of(args, process: str) -> dict[str, str]:
    """The topic remaps of ``process`` (a NodeSpec name): whatever speaks the Go2's own
    interface -- the LLC against it, the bridge playing the robot -- has the low-level
    pair on the robot's names (``names.ROBOT_REMAPS``)."""
    if robot_interface(args) and process in ("estimator", "bridge"):
        return dict(names.ROBOT_REMAPS)
    return {}


def ready_topic(args, process: str) -> str | None:
    """The absolute topic on which ``process`` publishes once it is up (READY_TOPICS)."""
    topic = READY_TOPICS[process]
    return None if topic is None else names.resolve(topic, args.namespace, remaps_of(args, process))


def cpu_plan(cpus: list[int]) -> dict[str, tuple[int, ...]]:
    """``--cpu-affinity auto``: the CPUs of each node in realtime mode, from the CPUs this
    process may use (``cpus``, sorted).

    The MPC needs ~0.7 of a CPU every tick and falls behind when it is preempted or
    moved; the bridge -> estimator/LLC -> bridge chain runs one after the other, so the
    two share a CPU.  The 50 Hz policy gets a third CPU where there is one; on two it is
    not pinned and takes whatever time either CPU has left (pinned beside the MPC, it
    was starved long enough for its action to go stale).  Fewer than two CPUs: no plan.
    """
    if len(cpus) < 2:
        return {}
    plan = {"bridge": (cpus[0],), "estimator": (cpus[0],), "ccmpc": (cpus[1],)}
    if len(cpus) >= 3:
        plan["policy"] = (cpus[2],)
    return plan


def _monitor_fifo() -> None:
    """This process (the monitor and its DDS threads) to SCHED_FIFO, after the children
    were started (they must not inherit it)."""
    from go2_common.realtime import set_fifo_process  # noqa: PLC0415

    try:
        set_fifo_process(os.getpid(), OBSERVER_FIFO_PRIORITY_LOCKSTEP)
    except OSError as exc:  # PermissionError included: stay a normal process
        print(f"bringup: monitor stays at normal priority ({exc})", file=sys.stderr)


def fifo_allowed() -> bool:
    """Whether this process may give its children SCHED_FIFO (root or an RTPRIO limit)."""
    if not hasattr(os, "sched_setscheduler"):
        return False
    import resource  # noqa: PLC0415

    return os.geteuid() == 0 or resource.getrlimit(resource.RLIMIT_RTPRIO)[0] > 0


def default_scheduling() -> str:
    """The default of ``--sched``: fifo where permitted, else none."""
    return "fifo" if fifo_allowed() else "none"


def _render_problem(backend: str) -> str | None:
    """Why offscreen rendering with MUJOCO_GL=``backend`` cannot work here, or None."""
    import ctypes.util  # noqa: PLC0415

    library = {"osmesa": "OSMesa", "egl": "EGL"}.get(backend)
    if library and ctypes.util.find_library(library) is None:
        package = {"OSMesa": "libosmesa6", "EGL": "libegl1"}[library]
        return (f"MUJOCO_GL={backend} needs lib{library} (Debian/Ubuntu: sudo apt-get install "
                f"{package}), or set MUJOCO_GL to a backend this machine has")
    return None


def ccmpc_params_problem(path: Path, namespace: str = names.DEFAULT_NAMESPACE) -> str | None:
    """Why ``path`` is not a usable CCMPC parameter file (None if it is): it must exist and
    hold ``ros__parameters`` that ROS gives the ``ccmpc`` node in ``namespace`` (a key
    ``/**/ccmpc``, or its full name) and that build a valid ``CcmpcConfig`` (node keys
    ``mode`` / ``cmd_vel`` / ``heading`` aside)."""
    from go2_common.config import ConfigError, config_from_dict, load_ros_parameters, unflatten  # noqa: PLC0415
    from ccmpc_node.config import CcmpcConfig  # noqa: PLC0415
    from ccmpc_node.node_config import CcmpcNodeConfig  # noqa: PLC0415

    if not path.is_file():
        return f"'{path}' is not a file"
    try:
        params = load_ros_parameters(path, "ccmpc", namespace)
    except ConfigError as exc:  # names the file
        return str(exc)
    try:
        nested = unflatten(params) if any("." in k for k in params) else dict(params)
        node_keys = {f.name for f in dataclasses.fields(CcmpcNodeConfig)}
        config_from_dict(CcmpcConfig, {k: v for k, v in nested.items() if k not in node_keys})
    except (ValueError, KeyError) as exc:  # ConfigError included
        return f"'{path}': {exc}"
    return None


class PolicyFileError(ValueError):
    """A ``--policy`` file that is not an exported policy."""


def policy_metadata(path: Path) -> dict:
    """``policy_meta.json`` of an exported policy (a TorchScript zip), read with zipfile so
    that no torch is needed.  Raises PolicyFileError."""
    import zipfile  # noqa: PLC0415

    if not path.is_file():
        raise PolicyFileError(f"'{path}' is not a file")
    try:
        with zipfile.ZipFile(path) as archive:
            members = [n for n in archive.namelist() if n.endswith("/extra/policy_meta.json")]
            text = archive.read(members[0]) if members else None
        meta = None if text is None else json.loads(text)
    except (zipfile.BadZipFile, OSError, ValueError) as exc:
        raise PolicyFileError(f"'{path}' is not an exported policy ({exc})") from None
    if meta is None:
        raise PolicyFileError(f"'{path}' has no policy_meta.json: not exported by "
                              "train_policy.py / export_policy.py")
    return meta


def policy_file_problem(path: Path, controller: str) -> str | None:
    """Why ``--policy path`` cannot drive ``controller`` (None if it can): the file must be
    an exported policy whose method is ``controller``."""
    spec = controller_spec(controller)
    if not spec.needs_policy:
        return f"controller {controller} runs no policy"
    try:
        meta = policy_metadata(path)
    except PolicyFileError as exc:
        return str(exc)
    if meta.get("method") != spec.variant:
        return f"'{path}' is a {meta.get('method')!r} policy, not {spec.variant!r}"
    return None


def _record_problem(bag: Path) -> str | None:
    """Why ``--record DIR`` cannot be written (None if it can): rosbag2 creates DIR
    itself and refuses one that exists; its parent must be a writable directory."""
    if bag.exists():
        return f"'{bag}' already exists (rosbag2 writes a new directory)"
    parent = bag.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot create '{parent}': {exc.strerror or exc}"
    if not os.access(parent, os.W_OK | os.X_OK):
        return f"'{parent}' is not writable"
    return None


def _wait_for_nodes(monitor: RunMonitor, executor, ready: dict[str, str | None], namespace: str,
                    group: ProcessGroup, timeout: float, stop: "_StopRequest") -> None:
    """Wait until every process of ``ready`` (NODE_NAMES key -> its ready topic, absolute,
    or None) is up: its node is in the graph, in ``namespace``, and it publishes there."""
    deadline = time.monotonic() + timeout
    missing = set(ready)
    while missing:
        stop.check()
        monitor.spin_others(executor, period_s=0.0)
        monitor.spin_ticks(0.05, executor)
        graph = set(monitor.get_node_names_and_namespaces())
        missing = {n for n in missing
                   if (NODE_NAMES[n], namespace) not in graph
                   or (ready[n] is not None and monitor.count_publishers(ready[n]) < 1)}
        crashed = group.crashed()
        if crashed:
            raise LaunchError(f"node(s) exited during start-up: {crashed}")
        if time.monotonic() > deadline:
            raise LaunchError(f"node(s) not up after {timeout:.0f} s: "
                              f"{sorted(NODE_NAMES[n] for n in missing)}")


def main(argv: list[str]) -> int:
    """Run ``bringup.py`` with ``argv``; return its exit code (128 + the signal number
    when SIGINT or SIGTERM stopped it)."""
    # Signals are ours, not rclpy's: its handler would shut the context down under the
    # monitor (an RCLError instead of a summary).  Ctrl-C and SIGTERM only set a flag,
    # which the start-up and run loops check; the stop then runs with the context intact.
    stop = _StopRequest()
    previous_handlers = {sig: signal.signal(sig, stop.handle) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _bringup(argv, stop)
    finally:
        for sig, handler in previous_handlers.items():
            signal.signal(sig, handler)


def _bringup(argv: list[str], stop: "_StopRequest") -> int:
    try:
        args = parse_args(argv)
    except OptionError as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return 2
    args.sched = args.sched or default_scheduling()
    try:
        scenario = parse_scenario(args.scenario or ["flat"])
    except ScenarioError as exc:
        print(f"bringup: bad --scenario: {exc}", file=sys.stderr)
        return 2
    problem = cmd_vel_problem(args.cmd_vel)
    if problem:
        print(f"bringup: --cmd-vel: {problem}", file=sys.stderr)
        return 2
    problem = _realtime_factor_problem(args)
    if problem:
        print(f"bringup: --realtime-factor: {problem}", file=sys.stderr)
        return 2
    if args.ccmpc_params:
        problem = ccmpc_params_problem(Path(args.ccmpc_params), args.namespace)
        if problem:
            print(f"bringup: --ccmpc-params: {problem}", file=sys.stderr)
            return 2
    if args.record:
        problem = _record_problem(Path(args.record))
        if problem:
            print(f"bringup: --record: {problem}", file=sys.stderr)
            return 2
    controller = args.controller or default_controller()
    if args.policy:
        problem = policy_file_problem(Path(args.policy), controller)
        if problem:
            print(f"bringup: --policy: {problem}", file=sys.stderr)
            return 2
    run_dir = _repo_root() / "runs" / datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    if robot_interface(args):
        from go2_common.robot_network import robot_environment  # noqa: PLC0415

        # --robot go2 defaults to the Go2's domain 0 (resolve_robot_options); the simulated
        # robot behind the unitree interface to the environment's domain, else Unitree's
        # simulator's 1.
        domain = args.domain_id if args.domain_id is not None else int(os.environ.get("ROS_DOMAIN_ID", "1"))
        # This process (the monitor) joins the robot's domain too.
        robot_env = robot_environment(args.network_interface, domain, run_dir)
        os.environ.update(robot_env)
        print("bringup: other ROS 2 tools join this graph with: export "
              + " ".join(f"{k}={robot_env[k]}" for k in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE",
                                                            "FASTRTPS_DEFAULT_PROFILES_FILE")))
        print(f"bringup: unitree_sdk2 interface on {args.network_interface}, DDS domain {domain}"
              + ("" if args.autostart else "; the LLC starts damped and waits for the operator "
                 "(stand_up, then start_locomotion: docs/robot.md)"))
    elif args.domain_id is not None:
        os.environ["ROS_DOMAIN_ID"] = str(args.domain_id)
    env = dict(os.environ)
    if args.viewer:
        if not (env.get("DISPLAY") or env.get("WAYLAND_DISPLAY")):
            print("bringup: --viewer needs a display (DISPLAY is not set); on a machine without "
                  "one: xvfb-run -a python3 scripts/bringup.py --viewer", file=sys.stderr)
            return 2
        env.setdefault("MUJOCO_GL", "glfw")  # the video (--render) then shares the display's GL
    if args.render:
        env.setdefault("MUJOCO_GL", "osmesa")
        problem = _render_problem(env["MUJOCO_GL"])
        if problem:
            print(f"bringup: --render: {problem}", file=sys.stderr)
            return 2
    print(f"bringup: controller {controller}, {args.mode} (scheduling {args.sched}), "
          + ("" if args.robot == "go2" else f"engine {args.engine}, ") + f"{args.duration:g} s, "
          f"cmd_vel {tuple(args.cmd_vel)}, {scenario.describe()}"
          + (f", CCMPC parameters {args.ccmpc_params}" if args.ccmpc_params else "")
          + (f", policy {args.policy}" if args.policy else "")
          + f"; logs in {run_dir / 'logs'}")
    try:
        specs = _node_specs(args, controller)
        pinned = {spec.name: spec.cpus for spec in specs if spec.cpus}
        if pinned:
            print("bringup: CPU affinity " + ", ".join(f"{name} {','.join(map(str, cpus))}"
                                                       for name, cpus in pinned.items()))
    except LaunchError as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        return 2

    cpu_start = time.process_time()
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    group = ProcessGroup(log_dir=run_dir / "logs")
    group.expected_exit.add("bridge")  # it stops by itself after --duration
    monitor, executor = None, SingleThreadedExecutor()
    code, wall_start, bag = 0, time.monotonic(), None
    usage = CpuUsage()
    try:
        stop.check()
        monitor = RunMonitor(tuple(args.cmd_vel), scenario,
                             pose_source="estimate" if robot_interface(args) else "ground_truth",
                             namespace=args.namespace)
        executor.add_node(monitor)
        if args.record:
            bag = _start_recorder(args, group, env)
        _start_nodes(args, specs, env, monitor, executor, group, stop)
        operator = None
        if robot_interface(args):
            _await_lowstate(monitor, executor, group, args, stop)
            _release_sport_mode(monitor, executor)
            if args.autostart:
                operator = AutoStart(monitor, executor)
        wall_start = time.monotonic()
        code = _run(monitor, executor, group, stop, usage,
                    wall_duration_s=args.duration if args.robot == "go2" else None, operator=operator)
    except LaunchError as exc:
        print(f"bringup: {exc}", file=sys.stderr)
        code = 1
    except _Interrupted as interrupt:
        print(f"bringup: {interrupt.signal_name}, stopping the nodes", file=sys.stderr)
        code = 128 + interrupt.signum
    finally:
        # A second Ctrl-C must not cut the stop short: the nodes log their statistics
        # and the recorder closes its bag.  stop_all ends within ~11 s in any case.
        stop.stopping = True
        wall = time.monotonic() - wall_start
        cpu = group.cpu_seconds()  # before stopping: the bridge may have exited already
        if monitor is not None and usage.samples:
            usage.add(time.monotonic(), monitor.last_sim_time, cpu)
        if monitor is not None and _may_be_standing(monitor, group, args):
            print(f"bringup: {_lie_down(monitor, executor, group)}")
        group.stop_all()
        if monitor is not None:  # the last few messages in flight
            for _ in range(20):
                monitor.spin_ticks(0.01, executor)
                # ... and the bridge's last /diagnostics (its final counts), which only the
                # executor serves (spin_others serves at most every 0.1 s).
                executor.spin_once(timeout_sec=0.0)
    try:
        if monitor is None:
            print("bringup: stopped before the run monitor was up; no summary", file=sys.stderr)
            return code
        if bag is not None and not (Path(bag) / "metadata.yaml").exists():
            print(f"bringup: no bag was written to {bag} (see the [recorder] lines above)",
                  file=sys.stderr)
            bag = None
        summary = summarize(monitor.record, controller=controller, mode=args.mode,
                            command=tuple(args.cmd_vel), sim_duration_s=monitor.last_sim_time,
                            wall_s=wall, bridge_stats=monitor.bridge_stats, bag=bag,
                            estimator_stats=monitor.estimator_stats)
        summary["scheduling"] = args.sched
        summary["robot"] = args.robot
        summary["interface"] = "unitree" if robot_interface(args) else "go2"
        #: Where the pose, velocity, progress and fall figures come from.
        summary["pose_source"] = "estimator" if monitor.pose_source == "estimate" else "ground_truth"
        summary["ccmpc_params"] = str(Path(args.ccmpc_params).resolve()) if args.ccmpc_params else None
        summary["policy"] = str(Path(args.policy).resolve()) if args.policy else None
        if TimingPolicy(args.mode).paced_by_wall_clock:
            summary["realtime_factor_target"] = args.realtime_factor
        summary["cpu_affinity"] = {name: list(cpus) for name, cpus in pinned.items()}
        summary["cpu_s"] = {name: round(value, 2) for name, value in cpu.items()}
        summary["cpu_s"]["bringup_monitor"] = round(time.process_time() - cpu_start, 2)
        summary.update(usage.report())
        # The result first: the DDS teardown below can hang (see _shut_down_ros).
        print("\n" + describe(summary))
        if args.summary:
            Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
            Path(args.summary).write_text(json.dumps(summary, indent=2) + "\n")
            print(f"summary written to {args.summary}")
    finally:
        if not _shut_down_ros(monitor):
            print(f"bringup: the DDS shutdown did not finish within {ROS_SHUTDOWN_TIMEOUT_S:g} s "
                  "(a Fast DDS deadlock); exiting without it", file=sys.stderr)
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code if sys.exc_info()[0] is None else 1)  # an error in flight: not 0
    return code


#: Wall seconds bringup gives the monitor's DDS teardown before it exits without it.
ROS_SHUTDOWN_TIMEOUT_S = TEARDOWN_TIMEOUT_S


def _shut_down_ros(monitor: RunMonitor | None, timeout_s: float | None = None) -> bool:
    """Destroy the monitor node and shut rclpy down; False if that did not finish within
    ``timeout_s`` (default ``ROS_SHUTDOWN_TIMEOUT_S``): a Fast DDS 2.14 deadlock
    (``go2_tools.dds_teardown``), after which bringup exits without waiting for it."""

    def teardown() -> None:
        try:
            if monitor is not None:
                monitor.destroy_node()
        finally:
            rclpy.try_shutdown()

    return finish_within(teardown, ROS_SHUTDOWN_TIMEOUT_S if timeout_s is None else timeout_s)


def _start_recorder(args, group: ProcessGroup, env: dict) -> str:
    """Start the recorder (the project's ``ros2 bag record``) as its own process; return the bag path.

    It starts before the nodes, so that it sees every topic from the first tick on."""
    bag = str(Path(args.record).resolve())
    # Relative names are the stack's (in --namespace; lowstate / lowcmd on the robot's names
    # against its interface, as the LLC has them).
    remaps = remaps_of(args, "estimator")
    topics = ([names.resolve(t.strip(), args.namespace, remaps)
               for t in args.record_topics.split(",") if t.strip()]
              if args.record_topics else ["-a"])
    group.start_command("recorder", ["ros2", "bag", "record", *topics, "-o", bag], env=env,
                        nice=PROCESS_NICE["recorder"] if args.sched == "nice" else 0,
                        rt_priority=(None if args.sched != "fifo" else
                                     OBSERVER_FIFO_PRIORITY_LOCKSTEP if TimingPolicy(args.mode).waits_for_inputs
                                     else RECORDER_FIFO_PRIORITY))
    return bag


def _start_nodes(args, specs: list[NodeSpec], env: dict, monitor: RunMonitor, executor,
                 group: ProcessGroup, stop: "_StopRequest") -> None:
    """Start the node processes and wait until each is up; then set the monitor's priority.

    Realtime: the bridge's clock runs from its start on, so it starts last, once the
    controller nodes are up (their set-up would otherwise eat into the run, and under
    SCHED_FIFO the running bridge would slow that set-up down).  Lockstep: all at
    once; the stack waits at tick 0 until every node answered."""
    units = launch_units(specs, args.compose)
    with_bridge = [u for u in units if any(s.name == "bridge" for s in u)]
    waves = ([[u for u in units if u not in with_bridge], with_bridge]
             if TimingPolicy(args.mode).paced_by_wall_clock else [units])
    for wave in waves:
        for unit in wave:
            stop.check()
            if len(unit) == 1:
                group.start(unit[0], env=env)
            else:
                group.start_composed(unit, env=env)
        _wait_for_nodes(monitor, executor, {s.name: ready_topic(args, s.name) for u in wave for s in u},
                        args.namespace, group, args.start_timeout, stop)
    if args.sched == "fifo" and TimingPolicy(args.mode).waits_for_inputs:
        _monitor_fifo()
    elif args.sched != "none":
        os.nice(MONITOR_NICE)  # after the children: they do not inherit it


#: The robot counts as down (lying) below this base height, m (standing ~0.30, lying ~0.12).
DOWN_HEIGHT_M = 0.16
#: How long bringup waits for a damped robot to lie down before it stops the nodes, s (wall).
LIE_DOWN_TIMEOUT_S = 5.0


def _may_be_standing(monitor: RunMonitor, group: ProcessGroup, args) -> bool:
    """Whether stopping now could drop a standing robot: the LLC still runs, the robot (or
    a simulation that is still running) is there, and its base is above DOWN_HEIGHT_M."""
    if "estimator" not in group.procs or group.exited("estimator"):
        return False
    if args.robot == "sim" and ("bridge" not in group.procs or group.exited("bridge")):
        return False  # the simulation is over
    heights = monitor.record.truth_height
    return not heights or heights[-1] > DOWN_HEIGHT_M


def _lie_down(monitor: RunMonitor, executor, group: ProcessGroup,
              timeout_s: float = LIE_DOWN_TIMEOUT_S) -> str:
    """Damp the motors through the LLC's ``damp`` service and wait (up to ``timeout_s``)
    until the base is below DOWN_HEIGHT_M; what happened, as a sentence."""
    from std_srvs.srv import Trigger  # noqa: PLC0415

    client = monitor.create_client(Trigger, "state_estimator/damp")
    try:
        answer = None
        if client.wait_for_service(timeout_sec=2.0):
            future = client.call_async(Trigger.Request())
            deadline = time.monotonic() + 2.0
            while not future.done() and time.monotonic() < deadline:
                executor.spin_once(timeout_sec=0.02)
            answer = future.result() if future.done() else None
        if answer is None:
            return "the LLC's damp service did not answer; stopping the nodes (the robot may drop)"
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not group.exited("estimator"):
            monitor.spin_ticks(0.05, executor)
            heights = monitor.record.truth_height
            if heights and heights[-1] < DOWN_HEIGHT_M:
                return f"damped the motors; the robot is down (base at {heights[-1]:.2f} m)"
        heights = monitor.record.truth_height
        return (f"damped the motors; after {timeout_s:g} s the base is still at "
                f"{heights[-1] if heights else float('nan'):.2f} m; stopping the nodes")
    finally:
        monitor.destroy_client(client)


class AutoStart:
    """``--autostart`` against the Go2's interface: the operator's part, through the LLC's
    services -- ``stand_up`` at once, ``start_locomotion`` once the LLC holds the pose."""

    def __init__(self, monitor: RunMonitor, executor) -> None:
        from std_srvs.srv import Trigger  # noqa: PLC0415

        self._monitor, self._executor = monitor, executor
        self._clients = {name: monitor.create_client(Trigger, f"state_estimator/{name}")
                         for name in ("stand_up", "start_locomotion")}
        self._request = Trigger.Request()
        self._pending = None  # (service name, future)
        self._done: list[str] = []
        for name, client in self._clients.items():
            if not client.wait_for_service(timeout_sec=10.0):
                raise LaunchError(f"the LLC's {name} service did not come up within 10 s")
        self._call("stand_up")

    def _call(self, name: str) -> None:
        self._pending = (name, self._clients[name].call_async(self._request))

    def step(self) -> None:
        """Called from the run loop: take an answer, send the next request when due."""
        if self._pending is not None:
            name, future = self._pending
            if not future.done():
                return
            answer = future.result()
            print(f"bringup: {name}: {answer.message}")
            self._pending = None
            if answer.success:
                self._done.append(name)
            else:
                return
        states = [state for _, state, _ in self._monitor.record.controller_states]
        if "start_locomotion" not in self._done and self._done and states and states[-1] == "HOLD":
            self._call("start_locomotion")


def _release_sport_mode(monitor: RunMonitor, executor) -> None:
    """Robot mode: release the Go2's sport mode (go2_common.motion_switcher) before the LLC
    may command the motors; a robot that keeps it stops the run."""
    from go2_common.motion_switcher import MotionSwitcherError, SportModeRelease  # noqa: PLC0415

    client = SportModeRelease(monitor, lambda t: executor.spin_once(timeout_sec=t))
    try:
        print(f"bringup: {client.release()}")
    except MotionSwitcherError as exc:
        raise LaunchError(str(exc)) from None
    finally:
        client.close()


def _await_lowstate(monitor: RunMonitor, executor, group: ProcessGroup, args,
                    stop: "_StopRequest") -> None:
    """Robot mode: wait (``--start-timeout``) until a LowState arrives on rt/lowstate."""
    from unitree_go.msg import LowState as RobotLowState  # noqa: PLC0415

    from go2_common.ros_support import ROBOT_READER_QOS  # noqa: PLC0415

    seen = []
    sub = monitor.create_subscription(RobotLowState, names.ROBOT_REMAPS[names.LOWSTATE],
                                      lambda raw: seen.append(raw), ROBOT_READER_QOS, raw=True)
    try:
        deadline = time.monotonic() + args.start_timeout
        while not seen:
            stop.check()
            executor.spin_once(timeout_sec=0.05)
            if group.crashed():
                raise LaunchError(f"node(s) exited during start-up: {group.crashed()}")
            if time.monotonic() > deadline:
                raise LaunchError(
                    f"no LowState on rt/lowstate (DDS domain {os.environ.get('ROS_DOMAIN_ID')}, "
                    f"interface {args.network_interface}) within {args.start_timeout:g} s: is the "
                    "robot on and in low-level mode, the cable in, the interface and domain right?")
    finally:
        monitor.destroy_subscription(sub)
    print(f"bringup: rt/lowstate arrives ({len(seen)} LowState(s) in the first wait)")


class _Interrupted(Exception):
    """SIGINT (Ctrl-C) or SIGTERM arrived: stop the nodes and write the summary."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum
        self.signal_name = "interrupted" if signum == signal.SIGINT else signal.Signals(signum).name


class _StopRequest:
    """SIGINT / SIGTERM handler that records the signal; ``check()`` raises ``_Interrupted``.

    Why not raise from the handler: Python runs it between any two bytecodes of the
    main thread, also inside callbacks whose exceptions it ignores (e.g. logging's
    at-fork hook during ``subprocess.Popen``), where the interrupt would be lost."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self.stopping = False  #: set once the nodes are being stopped

    def handle(self, signum: int, _frame) -> None:
        if self.signum is not None or self.stopping:
            print("bringup: still stopping the nodes (a few seconds at most)", file=sys.stderr, flush=True)
        if self.signum is None:
            self.signum = signum

    def check(self) -> None:
        if self.signum is not None and not self.stopping:
            raise _Interrupted(self.signum)


#: The processes without which nothing can damp the robot: the simulation and the LLC.
CRITICAL_NODES = ("bridge", "estimator")


def _run(monitor: RunMonitor, executor, group: ProcessGroup, stop: _StopRequest,
         usage: CpuUsage, wall_duration_s: float | None = None, operator: "AutoStart | None" = None) -> int:
    """Spin until the bridge finished (``--duration``; on a robot: ``wall_duration_s`` of
    wall time), a fall, or a crashed node; sample the nodes' CPU time into ``usage``
    meanwhile."""
    fall_seen = None
    last_cpu_sample = 0.0
    started = time.monotonic()
    while True:
        stop.check()
        monitor.spin_ticks(0.05, executor)
        monitor.spin_others(executor)
        if operator is not None:
            operator.step()
        if time.monotonic() - last_cpu_sample > 0.5:
            # remembered per node, also after a node exits
            usage.add(time.monotonic(), monitor.last_sim_time, group.cpu_seconds())
            last_cpu_sample = time.monotonic()
        crashed = group.crashed()
        if crashed:
            which = ", ".join(f"{n} (exit {c})" for n, c in crashed)
            if any(n in CRITICAL_NODES for n, _ in crashed):
                print(f"bringup: node crashed: {which}; stopping", file=sys.stderr)
            else:
                print(f"bringup: node crashed: {which}; the LLC damps the motors (its inputs are "
                      "stale) and bringup stops the rest once the robot is down", file=sys.stderr)
            return 1
        if wall_duration_s is not None and time.monotonic() - started >= wall_duration_s:
            return 0
        if "bridge" in group.procs and group.exited("bridge"):
            code = group.procs["bridge"].returncode
            if code != 0:
                print(f"bringup: the bridge ended its run but exited with code {code}", file=sys.stderr)
            return 0 if code == 0 else 1
        rec = monitor.record
        if rec.truth_t and fall_seen is None:
            fall_seen = fall_time(rec.truth_t[-1:], rec.truth_height[-1:], rec.truth_tilt[-1:],
                                  rec.locomotion_start_s)
        if fall_seen is not None and rec.truth_t[-1] > fall_seen + AFTER_FALL_S:
            print(f"bringup: the robot fell at t = {fall_seen:.2f} s; ending the run")
            return 0
