#!/usr/bin/env python3
"""Velocity tracking of the exported policies in the training environment (the sim-to-real table).

For each method of ``--methods`` whose ``src/policy_node/policies/<method>/policy.pt``
exists (missing ones are skipped with a note), runs ``--episodes`` parallel
episodes of ``--duration`` s at the fixed command ``--command`` (default 0.5 m/s
forward) in ``policy_node.env.Go2TrackingEnv`` (protocol: ``policy_node/evaluate.py``)
and writes the per-episode RMSEs of vx, vy (m/s) and wz (rad/s) and their
mean +- std to ``--out`` (JSON), and prints a table.

    python3 scripts/evaluate_policies.py [--methods ours,baseline,baseline_dr] [--episodes 10]
        [--out results/sim2real/training_env.json] [--randomize] [--pushes] [--no-obs-noise]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)

# Run inside the project environment (venv + workspace); sets it up on first use.
project_env.ensure_environment()

ROOT = Path(__file__).resolve().parent.parent
LABELS = {"ours": "Ours", "baseline": "Baseline", "baseline_dr": "Baseline-DR"}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--methods", default="ours,baseline,baseline_dr")
    ap.add_argument("--episodes", type=int, default=10)
    ap.add_argument("--duration", type=float, default=20.0, help="episode length, s")
    ap.add_argument("--command", default="0.5,0,0", help="vx,vy,wz (m/s, m/s, rad/s), a grid command")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--dataset", default=str(ROOT / "data" / "reference_dataset.npz"))
    ap.add_argument("--policies", default=str(ROOT / "src" / "policy_node" / "policies"))
    ap.add_argument("--randomize", action="store_true", help="training friction / mass randomisation")
    ap.add_argument("--pushes", action="store_true", help="training pushes")
    ap.add_argument("--no-obs-noise", action="store_true")
    ap.add_argument("--threads", type=int, default=2, help="rollout and torch threads")
    ap.add_argument("--out", default=str(ROOT / "results" / "sim2real" / "training_env.json"))
    args = ap.parse_args()

    import torch  # noqa: PLC0415
    from tqdm import tqdm  # noqa: PLC0415

    from policy_node.env import METHODS  # noqa: PLC0415
    from policy_node.evaluate import evaluate_in_training_env  # noqa: PLC0415

    torch.set_num_threads(max(1, args.threads))
    command = tuple(float(x) for x in args.command.split(","))
    methods = [m.strip() for m in args.methods.split(",") if m.strip()]
    bad = [m for m in methods if m not in METHODS]
    if bad or len(command) != 3:
        ap.error(f"unknown methods {bad} (choose from {METHODS}) or a command that is not vx,vy,wz")
    results = {}
    for method in methods:
        path = Path(args.policies) / method / "policy.pt"
        if not path.is_file():
            print(f"[evaluate] {method}: no policy at {path}, skipped", file=sys.stderr)
            continue
        steps = int(round(args.duration / 0.02))
        with tqdm(total=steps, unit="step", desc=method, dynamic_ncols=True, file=sys.stderr) as bar:
            res = evaluate_in_training_env(
                path, method, episodes=args.episodes, command=command, duration_s=args.duration,
                seed=args.seed, dataset=args.dataset, randomize=args.randomize, pushes=args.pushes,
                obs_noise=not args.no_obs_noise, nthread=args.threads,
                progress=lambda k: bar.update(k - bar.n))
        results[method] = res.to_dict()
    if not results:
        print("no policy to evaluate", file=sys.stderr)
        return 1
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"environment": "training (policy_node.env.Go2TrackingEnv)",
                               "results": results}, indent=2))
    print(f"\nTraining environment, command {command}, {args.episodes} episodes x {args.duration:g} s "
          f"(randomize={args.randomize}, pushes={args.pushes}, obs_noise={not args.no_obs_noise})")
    print(f"{'method':<12} {'RMSE vx (m/s)':>16} {'RMSE vy (m/s)':>16} {'RMSE wz (rad/s)':>16} {'falls':>6}")
    for method, r in results.items():
        cells = [f"{r[f'rmse_{a}_mean']:.3f} ± {r[f'rmse_{a}_std']:.3f}" if r[f"rmse_{a}_mean"] is not None
                 else "n/a" for a in ("vx", "vy", "wz")]
        print(f"{LABELS[method]:<12} {cells[0]:>16} {cells[1]:>16} {cells[2]:>16} "
              f"{r['falls']:>3}/{r['episodes']}")
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
