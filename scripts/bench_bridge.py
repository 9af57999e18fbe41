#!/usr/bin/env python3
"""Benchmark the MuJoCo bridge: ``python3 scripts/bench_bridge.py [--sim-seconds 10]``.

Prints one JSON line with
  * ``physics_steps_per_s``: the simulator core alone (command + step + sensors, no ROS);
  * ``lockstep``: ticks/s and real-time factor of the bridge node in lockstep with a
    minimal responder node in another process (``sim_bridge_node lowcmd_responder``,
    which answers every /lowstate with a /lowcmd and does nothing else), i.e. the
    real-time factor of the bridge alone;
  * ``realtime``: overrun and late-command counts of a realtime run of the same pair.
Target: lockstep real-time factor >= 3 on the 2-core reference machine.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402


def _core_steps_per_s(ticks: int = 3000) -> float:
    from go2_common import constants as C  # noqa: PLC0415
    from go2_common.types import MotorCommand  # noqa: PLC0415
    from sim_bridge_node.simulator import Go2Simulator, SimulatorConfig  # noqa: PLC0415

    sim = Go2Simulator(SimulatorConfig())
    sim.reset(0, initial="standing")
    cmd = MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=40.0, kd=1.0)
    start = time.perf_counter()
    for _ in range(ticks):
        sim.set_motor_command(cmd)
        sim.step_tick()
        sim.read_state()
    return ticks * sim.config.substeps / (time.perf_counter() - start)


def _run_bridge(mode: str, sim_seconds: float) -> dict:
    import rclpy  # noqa: PLC0415
    from rclpy.executors import SingleThreadedExecutor  # noqa: PLC0415
    from rclpy.parameter import Parameter  # noqa: PLC0415

    from sim_bridge_node.node import SimBridgeNode  # noqa: PLC0415

    responder = subprocess.Popen(
        [sys.executable, "-m", "sim_bridge_node.responder"], stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    try:
        rclpy.init()
        node = SimBridgeNode(parameter_overrides=[
            Parameter("mode", value=mode), Parameter("duration_s", value=sim_seconds),
            Parameter("initial_pose", value="standing")])
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # Exclude discovery: time from the first answered tick (run() restarts its clock then).
        start = time.monotonic()
        node.run(executor)
        wall = time.monotonic() - start
        stats = node.diagnostics(wall)
        node.destroy_node()
        rclpy.shutdown()
    finally:
        responder.terminate()
        responder.wait(timeout=10)
    return stats


def main() -> int:
    project_env.ensure_environment()
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=10.0, help="sim time per ROS run")
    args = parser.parse_args()
    core = _core_steps_per_s()
    lock = _run_bridge("lockstep", args.sim_seconds)
    real = _run_bridge("realtime", args.sim_seconds)
    ticks_per_s = lock["tick"] / (lock["sim_time_s"] / lock["rtf"]) if lock["rtf"] else 0.0
    print(json.dumps({
        "bench": "bridge",
        "physics_steps_per_s": round(core),
        "lockstep": {"ticks": lock["tick"], "ticks_per_s": round(ticks_per_s),
                     "real_time_factor": lock["rtf"], "timeouts": lock["lockstep_timeouts"],
                     "target_real_time_factor": 3.0},
        "realtime": {"ticks": real["tick"], "real_time_factor": real["rtf"],
                     "overruns": real["overruns"], "late_commands": real["late_commands"],
                     "late_fraction": round(real["late_commands"] / max(1, real["tick"]), 4)},
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
