#!/usr/bin/env python3
"""Export a checkpoint of a training run as a ``policy.pt`` the stack can run.

Usage::

    python3 scripts/export_policy.py training/ours --out /tmp/ours_1725/policy.pt
    python3 scripts/bringup.py --controller ours --policy /tmp/ours_1725/policy.pt

``RUN_DIR`` is a ``train_policy.py`` output folder (``config.json``, ``progress.csv``,
``model_<it>.pt``); ``--checkpoint`` picks one of its checkpoints (default: the newest).
The export carries the run's metadata at that iteration and ``interim: true``; a running
training is not disturbed (the checkpoint is only read).  Prints the path and the
iteration, env steps and mean reward of the checkpoint as one JSON line.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", metavar="RUN_DIR", help="training output folder, e.g. training/ours")
    ap.add_argument("--checkpoint", default=None, help="model_<it>.pt to export (default: the newest in RUN_DIR)")
    ap.add_argument("--out", required=True, metavar="FILE.pt", help="where to write the policy")
    args = ap.parse_args()
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    project_env.ensure_environment()
    for pkg in ("go2_common", "ccmpc_node", "policy_node"):
        sys.path.insert(0, str(ROOT / "src" / pkg))
    from policy_node.policy_io import load_policy  # noqa: PLC0415
    from policy_node.train import CheckpointError, export_checkpoint  # noqa: PLC0415

    try:
        path = export_checkpoint(args.run_dir, args.out, args.checkpoint)
    except (CheckpointError, FileNotFoundError) as exc:
        print(f"export_policy: {exc}", file=sys.stderr)
        return 2
    meta = load_policy(path).meta
    print(json.dumps({"policy": str(path), "method": meta["method"], "iterations": meta["iterations"],
                      "env_steps": meta["env_steps"], "mean_reward": meta["final_mean_reward"]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
