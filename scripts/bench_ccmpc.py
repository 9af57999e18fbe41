#!/usr/bin/env python3
"""Benchmark the CCMPC end to end (state in -> tau_ff out) on a synthetic trot.

A closed-loop roll-out of the controller on the nonlinear single-rigid-body
model at 500 Hz (``ccmpc_node.rollout.SrbdRollout``) with a varying command
(forward speed ramp, lateral and turning components), once with the nominal
MPC and once with the chance-constrained MPC.  Timed per call: the whole
``CcmpcController.step`` (gait, foot planning, IK, matrix updates, chance
tightening, OSQP, ``tau_ff`` through the pinocchio model).  The simulator and
the generation of the "measured" joint angles are outside the timed region.

Prints ONE JSON line::

    {"cycles": 2000, "rate_hz": 500, "nominal": {"median_ms": .., "p99_ms": ..,
     "max_ms": .., "cpu_median_ms": .., "iter_median": .., "iter_p99": ..,
     "solve_median_ms": .., "fallbacks": ..}, "chance_constrained": {...},
     "warmup": .., "loadavg": [..]}

With ``--pace-hz 500`` the chance-constrained MPC is timed a second time with its
calls spaced like the node's (one per 2 ms tick, sleeping in between), as
``chance_constrained_paced`` with ``cpu_median_ratio_to_back_to_back``: the per-cycle
CPU that a realtime budget needs on a shared machine (``bench_timing``).

Usage: ``python scripts/bench_ccmpc.py [--cycles 2000] [--warmup 100] [--pace-hz 500]
[--config src/ccmpc_node/config/ablations/v1_tuned.yaml]``
(run from the repository root; it puts ``src/go2_common`` and
``src/ccmpc_node`` on the path itself).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)

# Run inside the project environment (venv + workspace); sets it up on first use.
project_env.ensure_environment()

ROOT = Path(__file__).resolve().parent.parent
for pkg in ("go2_common", "ccmpc_node"):
    path = str(ROOT / "src" / pkg)
    if path not in sys.path:
        sys.path.insert(0, path)

import numpy as np  # noqa: E402

from bench_timing import CallTimer, TickPacer  # noqa: E402
from ccmpc_node.config import CcmpcConfig  # noqa: E402
from go2_common.config import load_config  # noqa: E402
from ccmpc_node.controller import CcmpcController  # noqa: E402
from ccmpc_node.rollout import SrbdRollout  # noqa: E402

RATE_HZ = 500
DT = 1.0 / RATE_HZ


def command_at(t: float) -> np.ndarray:
    """Synthetic command schedule: ramp to 0.8 m/s, some lateral and turning motion."""
    vx = min(0.8, 0.4 * t)
    vy = 0.2 * np.sin(0.5 * t)
    wz = 0.5 * np.sin(0.3 * t)
    return np.array([vx, vy, wz])


def run(chance_constrained: bool, cycles: int, warmup: int, pace_hz: float = 0.0,
        config: str | None = None) -> dict:
    """Time ``cycles`` controller steps after ``warmup`` untimed ones; ``pace_hz > 0``
    spaces the steps at that rate (the roll-out's own step stays between them);
    ``config``: a CCMPC parameter file over the defaults (e.g. an ablation)."""
    cfg = load_config(CcmpcConfig, config) if config else CcmpcConfig()
    cfg.chance.chance_constrained = chance_constrained
    ctrl = CcmpcController.from_model(cfg)
    ro = SrbdRollout(ctrl, command_at(0.0))
    timer, pacer = CallTimer(), TickPacer(pace_hz)
    iters, solve, statuses = [], [], []
    for i in range(warmup + cycles):
        ro.command = command_at(ro.t)
        base = ro.base_state()
        if i >= warmup:
            pacer.wait()
        timer.start()
        out = ctrl.step(base, ro.q, ro.command, ro.t)
        timer.stop()
        if i >= warmup:
            iters.append(out.iterations)
            solve.append(out.solve_time_s)
            statuses.append(int(out.status))
        ro.advance(out, DT)
    ms = np.asarray(timer.wall_ns[warmup:]) / 1e6
    cpu_ms = np.asarray(timer.cpu_ns[warmup:]) / 1e6
    it = np.asarray(iters)
    return {
        "median_ms": round(float(np.median(ms)), 4),
        "p99_ms": round(float(np.percentile(ms, 99)), 4),
        "max_ms": round(float(ms.max()), 4),
        "cpu_median_ms": round(float(np.median(cpu_ms)), 4),
        "cpu_p99_ms": round(float(np.percentile(cpu_ms, 99)), 4),
        "iter_median": float(np.median(it)),
        "iter_p99": float(np.percentile(it, 99)),
        "solve_median_ms": round(float(np.median(solve)) * 1e3, 4),
        "fallbacks": int(sum(s >= 2 for s in statuses)),
        "final_speed_mps": round(float(np.linalg.norm(ro.state.lin_vel[:2])), 3),
        "final_height_m": round(float(ro.state.position[2]), 4),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cycles", type=int, default=2000)
    ap.add_argument("--warmup", type=int, default=100)
    ap.add_argument("--pace-hz", type=float, default=0.0,
                    help="also time the chance-constrained MPC with its steps spaced at this rate "
                         "(500: as in the node); 0: only back-to-back")
    ap.add_argument("--config", default=None, metavar="YAML",
                    help="CCMPC parameters over the defaults, e.g. "
                         "src/ccmpc_node/config/ablations/v1_tuned.yaml (default: the defaults)")
    args = ap.parse_args()
    if args.cycles < 1 or args.warmup < 0 or args.pace_hz < 0:
        ap.error("--cycles must be >= 1, --warmup and --pace-hz >= 0")
    result = {"cycles": args.cycles, "rate_hz": RATE_HZ, "warmup": args.warmup, "config": args.config}
    result["nominal"] = run(False, args.cycles, args.warmup, config=args.config)
    result["chance_constrained"] = run(True, args.cycles, args.warmup, config=args.config)
    if args.pace_hz > 0:
        paced = run(True, args.cycles, args.warmup, args.pace_hz, config=args.config)
        paced["rate_hz"] = args.pace_hz
        paced["cpu_median_ratio_to_back_to_back"] = round(
            paced["cpu_median_ms"] / max(result["chance_constrained"]["cpu_median_ms"], 1e-9), 2)
        result["chance_constrained_paced"] = paced
    result["loadavg"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
