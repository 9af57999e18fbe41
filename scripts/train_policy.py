#!/usr/bin/env python3
"""Train one motion-tracking policy with PPO (rsl-rl-lib) in the MuJoCo training environment.

Usage (from anywhere; sets the environment up on first use)::

    python3 scripts/train_policy.py --method {ours,baseline,baseline_dr}
        [--iterations N] [--envs N] [--resume] [--seed N] [--out DIR]
        [--dataset data/reference_dataset.npz] [--save-interval N] [--no-install]
        [--joint-damping LOW HIGH | --model-damping] [--accept-change KEY]

Shows a progress bar (mean episode reward, reward per step, env steps/s); writes
TensorBoard scalars, ``progress.csv``, checkpoints ``model_<it>.pt`` and, when all
iterations are done, the exported ``policy.pt`` and ``MODEL_CARD.md`` into the
output folder (default ``runs/train/<method>/``), then copies those two to
``src/policy_node/policies/<method>/`` for the node (unless ``--no-install``).
``--resume`` continues an interrupted run from its newest checkpoint up to
``--iterations`` in total.  See ``src/policy_node/policy_node/train.py``.

Defaults (512 envs x 24 steps x 800 iterations, about 9.8 M env steps) fit about
40 minutes on this 2-core machine when nothing else loads it (measured: about 4k
env steps/s with the PPO update included; the paper's 5000 iterations x 4096 envs
on a GPU are ~50x more samples).  Run the three methods one after the other.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT / "src" / "go2_common"))
import project_env  # noqa: E402  (standard library only)
from go2_common.controllers import POLICY_CONTROLLERS as METHODS  # noqa: E402  (standard library only)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--method", required=True, choices=METHODS)
    ap.add_argument("--iterations", type=int, default=800, help="PPO iterations in total (default 800)")
    ap.add_argument("--envs", type=int, default=512, help="parallel environments (default 512)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--resume", action="store_true", help="continue from the newest checkpoint in --out")
    ap.add_argument("--out", default="", help="output folder (default runs/train/<method>)")
    ap.add_argument("--dataset", default=str(ROOT / "data" / "reference_dataset.npz"),
                    help='reference dataset (.npz), or "synthetic" (smoke tests only)')
    ap.add_argument("--save-interval", type=int, default=50, help="checkpoint every N iterations")
    ap.add_argument("--keep-checkpoints", type=int, default=0,
                    help="keep only the newest N checkpoints in --out (default 0: all)")
    ap.add_argument("--steps-per-env", type=int, default=24, help="rollout length per iteration")
    ap.add_argument("--threads", type=int, default=2, help="rollout and torch threads")
    ap.add_argument("--sustained-force", type=float, default=0.0, metavar="N",
                    help="sustained horizontal base forces up to N newtons in training "
                         "(policy_node/sustained_force.py; default 0: none, as the paper)")
    ap.add_argument("--force-probability", type=float, default=0.5,
                    help="with --sustained-force: share of the 4 s intervals that carry a force")
    ap.add_argument("--no-force-compensation", action="store_true",
                    help="with --sustained-force: no static MPC compensation in ours' tau_ff")
    ap.add_argument("--stance-reference", choices=("dataset", "anchored"), default="dataset",
                    help="stance legs' reference joint positions: the dataset's (default) or the IK "
                         "of the touchdown feet relative to the base, as the online CCMPC gives them")
    ap.add_argument("--velocity-feedforward", action="store_true",
                    help="ours only: the LLC's velocity reference of mpc_pd, (Kd + D) dq_ref more "
                         "feed-forward (beyond the paper's LLC; the policy records it and bringup "
                         "configures the LLC to match)")
    ap.add_argument("--joint-damping", type=float, nargs=2, metavar=("LOW", "HIGH"), default=None,
                    help="leg joints' viscous damping range, N m s/rad, drawn per model copy (default "
                         "0.1 2: Unitree's model to MuJoCo Menagerie's; LOW = HIGH fixes it)")
    ap.add_argument("--model-damping", action="store_true",
                    help="keep the model's joint damping (2), no randomisation (the runs before it existed)")
    ap.add_argument("--accept-change", action="append", default=[], metavar="KEY",
                    help="with --resume: change this resume-checked setting on purpose from here on, "
                         "e.g. env.randomization.joint_damping_range (recorded in config.json and "
                         "on the model card); repeatable")
    ap.add_argument("--no-install", action="store_true",
                    help="do not copy the exported policy to src/policy_node/policies/<method>/")
    args = ap.parse_args()

    # PyTorch's OpenMP threads spin-wait between parallel regions by default; on this shared
    # 2-core machine that starves the MuJoCo rollout threads and slows the PPO update ~4x
    # under load (measured).  Passive waiting must be set before torch is imported.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    project_env.ensure_environment()
    for pkg in ("go2_common", "ccmpc_node", "policy_node"):
        sys.path.insert(0, str(ROOT / "src" / pkg))
    from policy_node.env import EnvConfig, RandomizationConfig  # noqa: PLC0415
    from policy_node.sustained_force import SustainedForceConfig  # noqa: PLC0415
    from policy_node.train import PPOConfig, TrainConfig, train  # noqa: PLC0415

    ppo = PPOConfig(save_interval=args.save_interval, num_steps_per_env=args.steps_per_env)
    try:
        forces = SustainedForceConfig(max_n=args.sustained_force, probability=args.force_probability,
                                      compensate=not args.no_force_compensation)
    except ValueError as exc:
        ap.error(str(exc))
    if args.model_damping and args.joint_damping is not None:
        ap.error("--model-damping and --joint-damping exclude each other")
    randomization = RandomizationConfig(sustained_force=forces)
    if args.model_damping:
        randomization.joint_damping_range = None
    elif args.joint_damping is not None:
        randomization.joint_damping_range = tuple(args.joint_damping)
    env = EnvConfig(method=args.method, num_envs=args.envs, seed=args.seed, nthread=args.threads,
                    randomization=randomization,
                    stance_reference=args.stance_reference, velocity_feedforward=args.velocity_feedforward)
    cfg = TrainConfig(method=args.method, iterations=args.iterations, num_envs=args.envs, seed=args.seed,
                      out_dir=args.out, dataset=args.dataset, torch_threads=args.threads, ppo=ppo, env=env,
                      keep_checkpoints=args.keep_checkpoints)
    try:
        result = train(cfg, resume=args.resume, install=not args.no_install,
                       accept_changes=tuple(args.accept_change))
    except ValueError as exc:
        print(f"train_policy: {exc}", file=sys.stderr)
        return 2
    summary = {k: (str(v) if isinstance(v, Path) else v) for k, v in dataclasses.asdict(result).items()
               if k != "rows"}
    print(json.dumps(summary))
    return 0 if result.completed else 130


if __name__ == "__main__":
    sys.exit(main())
