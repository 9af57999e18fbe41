#!/usr/bin/env python3
"""Throughput of the bridge's simulator core (``SimBackend``) alone, no ROS.

For each engine and physics step (MuJoCo at 0.002 s and 0.001 s, PyBullet at its 0.001 s)
the robot stands on flat ground under a PD + feed-forward command, re-sent every tick as
the bridge does; a timed block is ``--ticks`` ticks of ``set_motor_command`` +
``step_tick`` + ``read_state``, repeated ``--repeats`` times; the median block gives
control ticks/s and physics steps/s.  For reference, the bare engine step on the same
model (``mujoco.mj_step`` from the standing keyframe; PyBullet's ``stepSimulation`` from
the standing reset, no torques) is timed the same way.

Prints one JSON line.  Usage::

    .venv/bin/python scripts/bench_sim_core.py [--ticks 2000] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)

# Run inside the project environment (venv + workspace); sets it up on first use.
project_env.ensure_environment()

_ROOT = Path(__file__).resolve().parents[1]
for _p in (_ROOT / "src" / "go2_common", _ROOT / "src" / "sim_bridge_node"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from go2_common.constants import DEFAULT_JOINT_POSITIONS, LEG_SIDE_SIGN  # noqa: E402
from go2_common.scene import SceneConfig  # noqa: E402
from sim_bridge_node.backend import SimulatorConfig, create_simulator  # noqa: E402
from sim_bridge_node.simulator import MotorCommand  # noqa: E402


def _median_seconds(block, repeats: int) -> float:
    block()  # warm-up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        block()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def bench(engine: str, physics_dt: float, ticks: int, repeats: int) -> dict:
    sim = create_simulator(engine, SimulatorConfig(scene=SceneConfig(physics_dt=physics_dt)))
    # Feed-forward ~ gravity compensation at the default pose (see the simulator tests):
    # hip -side * 0.0955 F, thigh -0.0156 F, calf 0.137 F, F = a quarter of the weight.
    force = sim.total_mass * 9.81 / 4.0
    tau = np.ravel([[-side * 0.0955 * force, -0.0156 * force, 0.137 * force] for side in LEG_SIDE_SIGN])
    cmd = MotorCommand.hold(DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5, tau=tau)

    def ticks_block() -> None:
        sim.reset(initial="standing")
        for _ in range(ticks):
            sim.set_motor_command(cmd)
            sim.step_tick()
            sim.read_state()

    def raw_block() -> None:
        if engine == "pybullet":
            import pybullet  # noqa: PLC0415

            sim.reset(initial="standing")
            for _ in range(ticks * sim.config.substeps):
                pybullet.stepSimulation(physicsClientId=sim._client)
            return
        data = mujoco.MjData(sim.model)
        mujoco.mj_resetDataKeyframe(sim.model, data, sim.model.key("home").id)
        for _ in range(ticks * sim.config.substeps):
            mujoco.mj_step(sim.model, data)

    t_ticks = _median_seconds(ticks_block, repeats)
    t_raw = _median_seconds(raw_block, repeats)
    steps = ticks * sim.config.substeps
    sim.close()
    return {
        "engine": engine,
        "physics_dt": physics_dt,
        "control_ticks_per_s": round(ticks / t_ticks, 1),
        "physics_steps_per_s": round(steps / t_ticks, 1),
        "us_per_tick": round(t_ticks / ticks * 1e6, 2),
        "realtime_factor": round(ticks * 0.002 / t_ticks, 2),
        "bare_engine_steps_per_s": round(steps / t_raw, 1),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    results = [bench(engine, dt, args.ticks, args.repeats)
               for engine, dt in (("mujoco", 0.002), ("mujoco", 0.001), ("pybullet", 0.001))]
    print(json.dumps({
        "bench": "sim_core", "ticks": args.ticks, "repeats": args.repeats, "statistic": "median",
        "mujoco": mujoco.__version__, "python": platform.python_version(), "results": results,
    }))


if __name__ == "__main__":
    main()
