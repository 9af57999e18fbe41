#!/usr/bin/env python3
"""Learning curves of the three policies (the paper's learning-efficiency figure).

Reads ``<runs>/<method>/progress.csv`` (written by ``scripts/train_policy.py``; else the
copy committed next to the policy, ``src/policy_node/policies/<method>/progress.csv``) for
ours, baseline and baseline_dr (whichever exist) and plots the mean episode reward
(``--metric``, default ``mean_reward``; ``mean_step_reward`` is the mean reward per
policy step) against environment steps and against wall time, side by side, as PNG, and
prints per method the iterations, env steps, wall time and the change of the metric over
the last 20 % of the iterations (< 2 %: flat, ``policy_node.convergence.reward_plateau``).

    python3 scripts/plot_learning_curves.py [--runs runs/train] [--out runs/train/learning_curves.png]
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)

# Run inside the project environment (venv + workspace); sets it up on first use.
project_env.ensure_environment()

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "src" / "policy_node"))
from policy_node.convergence import PLATEAU_TOLERANCE, PLATEAU_WINDOW, reward_plateau  # noqa: E402

METHODS = (("ours", "Ours"), ("baseline", "Baseline"), ("baseline_dr", "Baseline-DR"),
           # the ablation run of ours with the paper's LLC (docs/push_robustness.md), if present
           ("ours_paper_llc", "Ours, paper's LLC"))


def read_progress(path: Path, metric: str) -> tuple[list[float], list[float], list[float]]:
    steps, wall, value = [], [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            v = float(row[metric]) if row.get(metric) not in (None, "") else math.nan
            if math.isnan(v):
                continue
            steps.append(float(row["env_steps"]))
            wall.append(float(row["wall_time_s"]) / 60.0)
            value.append(v)
    return steps, wall, value


def ylabel_of(metric: str) -> str:
    return {"mean_reward": "mean episode reward", "mean_step_reward": "mean reward per step",
            "mean_episode_length": "mean episode length (steps)"}[metric]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", default=str(ROOT / "runs" / "train"))
    ap.add_argument("--out", default="")
    ap.add_argument("--note", default="", help="a line under the title (e.g. how the runs shared the CPU)")
    ap.add_argument("--metric", default="mean_reward",
                    choices=("mean_reward", "mean_step_reward", "mean_episode_length"))
    args = ap.parse_args()
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    runs = Path(args.runs)
    out = Path(args.out) if args.out else runs / "learning_curves.png"
    fig, (ax_steps, ax_wall) = plt.subplots(1, 2, figsize=(11, 4), sharey=True)
    found = 0
    for method, label in METHODS:
        path = runs / method / "progress.csv"
        if not path.is_file():  # the copy installed with the committed policy
            path = ROOT / "src" / "policy_node" / "policies" / method / "progress.csv"
        if not path.is_file():
            continue
        steps, wall, value = read_progress(path, args.metric)
        if not value:
            continue
        found += 1
        with open(path, newline="") as f:
            plateau = reward_plateau(list(csv.DictReader(f)), key=args.metric)
        flat = "n/a" if plateau is None else f"{plateau:+.1%} over the last {PLATEAU_WINDOW:.0%}"
        print(f"{label}: {len(value)} iterations, {steps[-1] / 1e6:.1f} M env steps, "
              f"{wall[-1]:.0f} min, {ylabel_of(args.metric)} {value[-1]:.3f}, change {flat} "
              f"({'flat' if plateau is not None and abs(plateau) < PLATEAU_TOLERANCE else 'not flat'}); "
              f"{path}")
        ax_steps.plot([s / 1e6 for s in steps], value, label=label)
        ax_wall.plot(wall, value, label=label)
    if not found:
        print(f"no progress.csv with data under {runs}/{{ours,baseline,baseline_dr}}", file=sys.stderr)
        return 1
    ylabel = ylabel_of(args.metric)
    ax_steps.set_xlabel("environment steps (millions)")
    ax_wall.set_xlabel("wall time (min)")
    ax_steps.set_ylabel(ylabel)
    for ax in (ax_steps, ax_wall):
        ax.grid(alpha=0.3)
        ax.legend()
    fig.suptitle("Learning curves (MuJoCo, CPU)" + (f"\n{args.note}" if args.note else ""))
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
