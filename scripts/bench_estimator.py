#!/usr/bin/env python3
"""Per-tick cost of the state estimator node's core (estimator + state machine + LLC).

One tick = what the node does per 2 ms LowState: ``ControlCore.on_mpc_output``
(an MPC output every tick), ``on_policy_action`` (every 10th tick, 50 Hz) and
``control_tick(lowstate)``: input validation, leg kinematics
(``go2_common.leg_kinematics``), contact probability, orientation, Kalman predict +
update, the safety state machine and the LLC command.  The inputs are a
synthetic trotting robot (pre-generated, not timed); the core is first driven
through PASSIVE -> STAND_UP -> HOLD into LOCOMOTION, then ``--ticks`` ticks are
timed one by one (wall time and the thread's CPU time).  Component costs
(kinematics alone, estimator alone) are timed the same way for the breakdown.

Back-to-back ticks run with hot caches; the node does one tick every 2 ms and waits
in between, which costs more CPU per tick on a shared machine (``bench_timing``).
``--pace-hz 500`` times a second series of ``--ticks`` ticks spaced like that and
adds it as ``paced`` (CPU and wall figures, and the ratio of the CPU medians; same
run, so the ratio is comparable even on a noisy machine).

Prints one JSON line: median / p99 / max per tick in microseconds, medians of
blocks of 1000 ticks, the target, the breakdown and the 1-minute load average
(timings on a shared 2-core machine rise with its load).  Usage::

    PYTHONPATH=src/go2_common:src/state_estimator_node .venv/bin/python scripts/bench_estimator.py
    ... --backend filterpy --controller mpc_pd --ticks 5000
    ... --pace-hz 500
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src" / "go2_common"))
import project_env  # noqa: E402  (standard library only)
from go2_common.controllers import CONTROLLERS  # noqa: E402  (standard library only)

# Run inside the project environment (venv + workspace); sets it up on first use.
project_env.ensure_environment()

import numpy as np

_ROOT = Path(__file__).resolve().parents[1]
for _p in (_ROOT / "src" / "go2_common", _ROOT / "src" / "state_estimator_node"):
    if str(_p) not in sys.path:
        sys.path.insert(0, str(_p))

from bench_timing import CallTimer, TickPacer, stats_us  # noqa: E402
from go2_common.constants import CONTROL_DT, DEFAULT_JOINT_POSITIONS, LYING_JOINT_POSITIONS  # noqa: E402
from go2_common.types import LowStateData, MpcOutputData, PolicyActionData  # noqa: E402

from state_estimator_node.config import KalmanConfig, LLCConfig, StateEstimatorConfig  # noqa: E402
from state_estimator_node.core import ControlCore  # noqa: E402
from state_estimator_node.estimator import StateEstimator, foot_kinematics_base  # noqa: E402

TARGET_MEDIAN_US = 200.0


def make_inputs(n: int, start_tick: int, rng: np.random.Generator):
    """Synthetic trot: joint angles oscillating around the default pose, IMU near upright."""
    lows, mpcs, pols = [], [], []
    for k in range(start_tick, start_tick + n):
        t = k * CONTROL_DT
        phase = 2.0 * np.pi * t / 0.4
        q = DEFAULT_JOINT_POSITIONS + 0.15 * np.sin(phase + np.repeat([0.0, np.pi, np.pi, 0.0], 3))
        dq = 0.15 * (2.0 * np.pi / 0.4) * np.cos(phase + np.repeat([0.0, np.pi, np.pi, 0.0], 3))
        yaw = 0.05 * np.sin(0.5 * t)
        quat = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]) + rng.normal(0, 1e-3, 4)
        stance = np.array([1.0, 0.0, 0.0, 1.0]) if np.sin(phase) >= 0 else np.array([0.0, 1.0, 1.0, 0.0])
        lows.append(
            LowStateData(
                tick=k,
                stamp=t,
                q=q + rng.normal(0, 1e-3, 12),
                dq=dq + rng.normal(0, 1e-2, 12),
                quaternion=quat / np.linalg.norm(quat),
                gyroscope=rng.normal(0, 0.02, 3),
                accelerometer=np.array([0.0, 0.0, 9.81]) + rng.normal(0, 0.1, 3),
                foot_force=60.0 * stance + rng.normal(0, 1.0, 4),
            )
        )
        mpcs.append(
            MpcOutputData(
                tick=k - 1 if k > 0 else 0,
                stamp=t,
                tau_ff=rng.normal(0, 3.0, 12),
                q_ref=q,
                contact=stance,
                phase_time_left=np.full(4, 0.2 - (t % 0.2)),
            )
        )
        pols.append(PolicyActionData(tick=k, stamp=t, action=q + 0.01) if k % 10 == 0 else None)
    return lows, mpcs, pols


def time_ticks(core: ControlCore, inputs, ticks: range, pace_hz: float = 0.0) -> CallTimer:
    """Feed ``core`` the inputs of ``ticks`` (one tick = MPC output, policy action on
    policy ticks, ``control_tick``), timing each tick; ``pace_hz > 0`` spaces them."""
    lows, mpcs, pols = inputs
    timer, pacer = CallTimer(), TickPacer(pace_hz)
    for k in ticks:
        pacer.wait()
        timer.start()
        core.on_mpc_output(mpcs[k])
        if pols[k] is not None:
            core.on_policy_action(pols[k])
        core.control_tick(lows[k])
        timer.stop()
    return timer


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ticks", type=int, default=5000)
    ap.add_argument("--backend", choices=("fast", "filterpy"), default="fast")
    ap.add_argument("--controller", choices=CONTROLLERS, default="ours")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--pace-hz", type=float, default=0.0,
                    help="also time --ticks ticks spaced at this rate (500: as in the node); 0: only back-to-back")
    args = ap.parse_args()
    if args.ticks < 1 or args.pace_hz < 0:
        ap.error("--ticks must be >= 1 and --pace-hz >= 0")
    rng = np.random.default_rng(args.seed)

    cfg = StateEstimatorConfig(kalman=KalmanConfig(backend=args.backend), llc=LLCConfig(controller=args.controller))
    core = ControlCore(cfg)
    warm = int(round((cfg.safety.passive_duration_s + cfg.safety.stand_up_duration_s + cfg.safety.hold_duration_s) / CONTROL_DT)) + 50
    paced_ticks = args.ticks if args.pace_hz > 0 else 0
    lows, mpcs, pols = make_inputs(warm + args.ticks + paced_ticks, 0, rng)
    # Warm-up: lying -> standing -> locomotion (joint angles of the warm-up are not physical; fine).
    for k in range(warm):
        lows[k].q = LYING_JOINT_POSITIONS if k < 100 else DEFAULT_JOINT_POSITIONS
        core.on_mpc_output(mpcs[k])
        if pols[k] is not None:
            core.on_policy_action(pols[k])
        core.control_tick(lows[k])
    if str(core.state) != "LOCOMOTION":
        print(json.dumps({"error": f"core did not reach LOCOMOTION (state {core.state})"}))
        return 1

    gc_was = gc.isenabled()
    inputs = (lows, mpcs, pols)
    back_to_back = time_ticks(core, inputs, range(warm, warm + args.ticks))
    timings = back_to_back.wall_ns
    total = stats_us(timings)
    paced = None
    if paced_ticks:
        start = warm + args.ticks
        timer = time_ticks(core, inputs, range(start, start + paced_ticks), args.pace_hz)
        cpu_ratio = float(np.median(timer.cpu_ns)) / max(float(np.median(back_to_back.cpu_ns)), 1.0)
        paced = {"rate_hz": args.pace_hz, **stats_us(timer.cpu_ns, "cpu_"),
                 **stats_us(timer.wall_ns, "wall_"),
                 "cpu_median_ratio_to_back_to_back": round(cpu_ratio, 2)}
    final_state = str(core.state)
    # Medians of consecutive blocks of 1000 ticks: shows load from other processes
    # (this machine is shared) as blocks that are slower than the rest.
    blocks = [
        round(float(np.median(timings[i : i + 1000])) / 1000.0, 1) for i in range(0, len(timings), 1000)
    ]

    # Breakdown: kinematics alone, estimator alone (same inputs).
    kin, est_t = [], []
    est = StateEstimator(cfg.kalman, cfg.contact)
    pc = time.perf_counter_ns
    for k in range(warm, warm + args.ticks):
        low = lows[k]
        t0 = pc()
        foot_kinematics_base(low.q, low.dq)
        t1 = pc()
        est.update(low, mpcs[k].contact, mpcs[k].phase_time_left)
        t2 = pc()
        kin.append(t1 - t0)
        est_t.append(t2 - t1)

    result = {
        "bench": "state_estimator_core_tick",
        "ticks": args.ticks,
        "backend": args.backend,
        "controller": args.controller,
        **total,
        "cpu_median_us": stats_us(back_to_back.cpu_ns)["median_us"],
        "block_medians_us": blocks,
        "target_median_us": TARGET_MEDIAN_US,
        "meets_target": total["median_us"] <= TARGET_MEDIAN_US,
        "final_state": final_state,
        "kinematics_median_us": stats_us(kin)["median_us"],
        "estimator_incl_kinematics_median_us": stats_us(est_t)["median_us"],
        "gc_enabled": gc_was,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpu_count": os.cpu_count(),
        "loadavg_1min": round(os.getloadavg()[0], 2),
    }
    if paced is not None:
        result["paced"] = paced
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
