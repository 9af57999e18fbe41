#!/usr/bin/env python3
"""Throughput of the training environment, alone and with the PPO update.

1. Environment only: ``--steps`` policy steps of ``--envs`` envs with random actions
   (N(0, 1), the initial policy's spread): physics (``mujoco.rollout``, ``--threads``),
   observations and rewards; policy steps per second (median of 4 blocks, and the best).
2. With PPO: ``--iterations`` rsl-rl-lib iterations (24 steps per env, then the
   [512, 256, 128] actor-critic update, 5 epochs x 4 mini-batches); policy steps per
   second over collection + update, and the split.

Prints one JSON line (targets: >= 10k env-only steps/s, aim 20k).  Uses the reference
dataset ``data/reference_dataset.npz`` if present, else the synthetic one.  Timings on
this shared 2-core machine depend on its load: the 1-minute load average is printed, and
the environment's CPU time per step (all threads), with the rate it implies when the
``--threads`` cores are free.

    python3 scripts/bench_training.py [--envs 1024] [--steps 50] [--iterations 2] [--method ours]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))
sys.path.insert(0, str(ROOT / "src" / "go2_common"))
import project_env  # noqa: E402  (standard library only)
from go2_common.controllers import POLICY_CONTROLLERS as METHODS  # noqa: E402  (standard library only)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--envs", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--iterations", type=int, default=2)
    ap.add_argument("--method", default="ours", choices=METHODS)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--physics-dt", type=float, default=0.005)
    ap.add_argument("--dataset", default=str(ROOT / "data" / "reference_dataset.npz"))
    args = ap.parse_args()

    # PyTorch's OpenMP threads spin-wait between parallel regions by default; on this shared
    # 2-core machine that starves the MuJoCo rollout threads and slows the PPO update ~4x
    # under load (measured).  Passive waiting must be set before torch is imported.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    project_env.ensure_environment()
    for pkg in ("go2_common", "ccmpc_node", "policy_node"):
        sys.path.insert(0, str(ROOT / "src" / pkg))
    import torch  # noqa: PLC0415

    from policy_node.env import EnvConfig, Go2TrackingEnv  # noqa: PLC0415
    from policy_node.train import PPOConfig, load_reference, make_runner  # noqa: PLC0415

    torch.set_num_threads(args.threads)
    dataset = args.dataset if Path(args.dataset).is_file() else "synthetic"
    reference = load_reference(dataset)
    substeps = int(round(0.02 / args.physics_dt))
    cfg = EnvConfig(method=args.method, num_envs=args.envs, nthread=args.threads,
                    physics_dt=args.physics_dt, substeps=substeps)
    env = Go2TrackingEnv(cfg, reference)
    gen = torch.Generator().manual_seed(0)
    for _ in range(10):
        env.step(torch.randn(args.envs, 12, generator=gen))
    block_rates = []  # the machine is shared: time blocks, report the median and the best
    block = max(1, args.steps // 4)
    cpu0 = time.process_time()
    for _ in range(4):
        t0 = time.perf_counter()
        for _ in range(block):
            env.step(torch.randn(args.envs, 12, generator=gen))
        block_rates.append(args.envs * block / (time.perf_counter() - t0))
    env_rate = statistics.median(block_rates)
    # CPU time (all threads) per env step: what the rate would be with the cores to ourselves.
    cpu_per_step = (time.process_time() - cpu0) / (4 * block * args.envs)

    ppo = PPOConfig()
    runner = make_runner(env, ppo, None)
    times = []
    original = runner.logger.log

    def hook(**kw):
        times.append((kw["collect_time"], kw["learn_time"]))
        return original(**kw)

    runner.logger.log = hook
    runner.learn(1)  # warm-up (first backward passes are slower)
    times.clear()
    t0 = time.perf_counter()
    runner.learn(args.iterations)
    total = time.perf_counter() - t0
    best = min(c + u for c, u in times)
    env.close()
    collect = sum(t[0] for t in times) / len(times)
    learn = sum(t[1] for t in times) / len(times)
    steps_per_iter = ppo.num_steps_per_env * args.envs
    print(json.dumps({
        "envs": args.envs,
        "method": args.method,
        "physics": f"{args.physics_dt} s x {substeps}",
        "threads": args.threads,
        "env_steps_per_s": round(env_rate),
        "env_steps_per_s_best_block": round(max(block_rates)),
        "env_cpu_us_per_step": round(1e6 * cpu_per_step, 1),
        "env_steps_per_s_if_cores_free": round(max(1, args.threads) / cpu_per_step),
        "with_ppo_steps_per_s": round(args.iterations * steps_per_iter / total),
        "with_ppo_steps_per_s_best_iteration": round(ppo.num_steps_per_env * args.envs / best),
        "iteration_time_s": round(total / args.iterations, 3),
        "collection_time_s": round(collect, 3),
        "update_time_s": round(learn, 3),
        "steps_per_iteration": steps_per_iter,
        "dataset": dataset if dataset == "synthetic" else Path(dataset).name,
        "target_env_steps_per_s": 10000,
        "aim_env_steps_per_s": 20000,
        "load_avg_1min": round(os.getloadavg()[0], 2),
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
