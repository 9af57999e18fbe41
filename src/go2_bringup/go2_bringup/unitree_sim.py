"""``python3 scripts/unitree_sim.py``: the project's MuJoCo Go2 behind the Go2's own DDS
interface, as Unitree's simulator (unitree_mujoco) serves it: unitree_sdk2's rt/lowstate
and rt/lowcmd, CRC-checked commands, realtime, on DDS domain 1 over ``lo`` by default.

Point the stack at it as at a robot, from another terminal::

    python3 scripts/unitree_sim.py
    python3 scripts/bringup.py --robot go2 --network-interface lo --domain-id 1 --autostart

It runs until Ctrl-C (or ``--duration``).  It also publishes /sim/ground_truth on the same
domain, for evaluation only: the stack in robot mode never reads it.  Its Go2's joints
have the damping of Unitree's MJCF (0.1 N m s/rad, ``constants.ROBOT_JOINT_DAMPING``), as a
real Go2 would, not the simulation model's 2.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
from pathlib import Path

from go2_bringup.cli import FIFO_PRIORITY, _config_file, _domain_id, _number, _seed, cpu_plan, fifo_allowed
from go2_bringup.launcher import LaunchError, NodeSpec, ProcessGroup
from go2_common.constants import ROBOT_JOINT_DAMPING
from go2_common.robot_network import NetworkInterfaceError, robot_environment
from go2_common.scenario import ScenarioError, parse_scenario

#: Unitree's simulator's defaults (unitree_mujoco simulate_python/config.py).
DEFAULT_DOMAIN_ID = 1
DEFAULT_INTERFACE = "lo"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="unitree_sim.py", description=__doc__.splitlines()[0])
    p.add_argument("--domain-id", type=_domain_id, default=DEFAULT_DOMAIN_ID, metavar="N",
                   help=f"DDS domain (default {DEFAULT_DOMAIN_ID}, as Unitree's simulator)")
    p.add_argument("--network-interface", metavar="IFACE", default=DEFAULT_INTERFACE,
                   help=f"network interface DDS runs on (default {DEFAULT_INTERFACE})")
    p.add_argument("--scenario", action="append", default=[], metavar="SPEC",
                   help="as bringup.py's --scenario (terrain, pushes, payloads)")
    p.add_argument("--duration", type=_number("non_negative"), default=0.0, metavar="SECONDS",
                   help="stop after this much sim time (default 0: until Ctrl-C)")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the sensor noise and terrain")
    p.add_argument("--sensor-noise", action="store_true", help="noise on encoders, gyro, accelerometer")
    return p


def main(argv: list[str]) -> int:
    args = build_parser().parse_args(argv)
    try:
        scenario = parse_scenario(args.scenario or ["flat"])
        env_overrides = robot_environment(args.network_interface, args.domain_id,
                                          Path("/tmp") / f"go2_unitree_sim_{args.domain_id}")
    except (ScenarioError, NetworkInterfaceError, ValueError) as exc:
        print(f"unitree_sim: {exc}", file=sys.stderr)
        return 2
    env = {**os.environ, **env_overrides}
    spec = NodeSpec("bridge", "sim_bridge_node", "sim_bridge_node", _config_file("sim_bridge_node"),
                    {"mode": "realtime", "interface": "unitree", "duration_s": float(args.duration),
                     "scenario": "+".join(args.scenario) or "flat", "seed": args.seed,
                     "sensor_noise": bool(args.sensor_noise), "use_sim_time": False,
                     # A Go2's joints (Unitree's MJCF), not the simulation model's: bringup
                     # --robot go2 compensates that damping (go2_common.constants).
                     "joint_damping": ROBOT_JOINT_DAMPING})
    # The robot's motor loop: above the stack's nodes under SCHED_FIFO, and on the CPU that
    # bringup's realtime plan gives the bridge (beside the estimator/LLC, whose work follows
    # each of its steps; elsewhere, three busy SCHED_FIFO processes on two CPUs hit the
    # kernel's RT throttling, which stalls them all for ~50 ms).
    spec.rt_priority = FIFO_PRIORITY["bridge"] if fifo_allowed() else None
    if hasattr(os, "sched_getaffinity"):
        spec.cpus = cpu_plan(sorted(os.sched_getaffinity(0))).get("bridge")
    print(f"unitree_sim: the Go2 on rt/lowstate, rt/lowcmd (DDS domain {args.domain_id}, "
          f"{args.network_interface}), {scenario.describe()}; Ctrl-C stops it")
    stopping = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, _frame: stopping.append(signum))
    group = ProcessGroup()
    group.expected_exit.add("bridge")
    try:
        group.start(spec, env=env)
        while not stopping and not group.exited("bridge"):
            time.sleep(0.1)
    except LaunchError as exc:
        print(f"unitree_sim: {exc}", file=sys.stderr)
        return 1
    finally:
        group.stop_all()
    if stopping:
        return 128 + stopping[0]
    return group.procs["bridge"].returncode or 0
