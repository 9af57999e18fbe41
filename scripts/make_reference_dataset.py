#!/usr/bin/env python3
"""Generate the CCMPC reference dataset over the paper's command grid.

One periodic gait cycle per command (vx in [-0.5, 1], vy in [-0.5, 0.5], wz in
[-1, 1], step 0.1: 3696 commands x 20 steps), rolled out on the single-rigid-body
model from the desired state after one warm-up cycle; schema in
``ccmpc_node/dataset.py``.  The robot's mass
and inertia come from the pinocchio model of the packaged MJCF.

Usage (from the repository root)::

    python scripts/make_reference_dataset.py [--out data/reference_dataset.npz]
        [--nominal] [--config ccmpc.yaml] [--step 0.1] [--workers N]
        [--warmup-cycles 1] [--no-progress]

Prints the output path, size, sha256, the generation time and how periodic the
cycles are (mean velocity against the command).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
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

from go2_common.config import load_config  # noqa: E402

from ccmpc_node.config import CcmpcConfig  # noqa: E402
from ccmpc_node.controller import CcmpcController  # noqa: E402
from ccmpc_node.dataset import (GRID_STEP, WARMUP_CYCLES, command_grid, dataset_meta,  # noqa: E402
                                generate_reference_dataset, periodicity_report, save_dataset)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "data" / "reference_dataset.npz"))
    ap.add_argument("--config", help="ros__parameters YAML of the CCMPC node (default: built-in defaults)")
    ap.add_argument("--nominal", action="store_true", help="nominal MPC instead of chance-constrained")
    ap.add_argument("--step", type=float, default=GRID_STEP, help=f"grid step (default {GRID_STEP:g})")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1,
                    help="processes rolling out the commands (default: one per CPU)")
    ap.add_argument("--warmup-cycles", type=int, default=WARMUP_CYCLES,
                    help=f"gait cycles dropped before the stored one (default {WARMUP_CYCLES})")
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args()

    cfg = load_config(CcmpcConfig, args.config) if args.config else CcmpcConfig()
    if args.nominal:
        cfg.chance.chance_constrained = False
    ctrl = CcmpcController.from_model(cfg)
    lim = cfg.command_limits
    gx, gy, gw, cmds = command_grid(lim.vx, lim.vy, lim.wz, args.step)
    t0 = time.time()
    if args.workers < 1 or args.warmup_cycles < 0:
        ap.error("--workers must be >= 1 and --warmup-cycles >= 0")
    data = generate_reference_dataset(ctrl, cmds, (gx, gy, gw), progress=not args.no_progress,
                                      warmup_cycles=args.warmup_cycles, workers=args.workers)
    elapsed = time.time() - t0
    fallbacks = int((data["status"] >= 2).sum())
    periodicity = periodicity_report(data)
    # (No timing in the stored meta: the file is a pure function of code + config.)
    meta = dataset_meta(ctrl, grid_step=args.step, fallback_steps=fallbacks,
                        warmup_cycles=args.warmup_cycles, periodicity=periodicity)
    digest = save_dataset(args.out, data, meta)
    out = Path(args.out)
    print(json.dumps({
        "path": str(out),
        "commands": int(cmds.shape[0]),
        "steps_per_cycle": int(data["time"].size),
        "size_bytes": out.stat().st_size,
        "sha256": digest,
        "generation_time_s": round(elapsed, 1),
        "fallback_steps": fallbacks,
        "chance_constrained": cfg.chance.chance_constrained,
        "periodicity": periodicity,
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
