"""``python3 scripts/run_experiments.py``: the paper's experiments through the full ROS stack.

Every trial is one ``scripts/bringup.py`` run (bridge in lockstep, estimator +
LLC, CCMPC, policy) recording one rosbag2; see ``protocols`` for what each
experiment runs and ``runner`` for the files it writes.  After the runs the
tables and plots of each experiment are (re)written, and ``REPORT.md`` puts
them beside the paper's numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

from go2_common.controllers import CONTROLLERS, POLICY_CONTROLLERS, spec as controller_spec
from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import report as R
from go2_bringup.experiments import runner
from sim_bridge_node.engines import ENGINES



def _controller_list(text: str) -> tuple[str, ...]:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    bad = [n for n in names if n not in CONTROLLERS]
    if bad or not names:
        raise argparse.ArgumentTypeError(f"unknown controller(s) {bad}; choose from {', '.join(CONTROLLERS)}")
    return names


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="run_experiments.py", description=__doc__.splitlines()[0])
    p.add_argument("--experiment", default="all", choices=(*P.EXPERIMENTS, "all"))
    p.add_argument("--controllers", type=_controller_list, default=POLICY_CONTROLLERS,
                   help="comma-separated: ours,baseline,baseline_dr[,mpc_pd]")
    p.add_argument("--trials", type=int, default=10, help="repeats per condition (the paper: 10)")
    p.add_argument("--out", default=None, help="output folder (trials/, series/, bags/, tables, plots); "
                   "default results, or results/pybullet with --engine pybullet (REPORT.md takes its "
                   "tables and sim-to-real column from there)")
    p.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                   help="the bridge's physics engine of every trial (bringup.py --engine)")
    p.add_argument("--jobs", type=int, default=1,
                   help="trials in parallel (each its own ROS_DOMAIN_ID); 1 per 2 free cores is sensible")
    p.add_argument("--seed", type=int, default=0, help="base seed (trial k uses seed*1000+k)")
    p.add_argument("--domain-base", type=int, default=runner.DOMAIN_ID_BASE,
                   help="ROS_DOMAIN_ID of job 1 (job k: base + k - 1); give two run_experiments.py "
                        "running at once bases at least --jobs apart")
    p.add_argument("--reduced", action="store_true",
                   help="short protocols (one level, a few seconds) that check the pipeline end to end")
    p.add_argument("--ccmpc-params", metavar="FILE.yaml", default=None,
                   help="CCMPC parameters over its defaults for every trial (an ablation, e.g. "
                        "src/ccmpc_node/config/ablations/original_ccmpc.yaml); give it its own --out")
    p.add_argument("--sched", choices=("fifo", "nice", "none"), default=None,
                   help="bringup's --sched for every trial (lockstep results do not depend on it; "
                        "none leaves CPU to other jobs such as a training run). Default: bringup's")
    p.add_argument("--no-bags", action="store_true", help="do not record bags (no series-based plots)")
    p.add_argument("--report-only", action="store_true", help="only rewrite tables, plots and REPORT.md")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.trials < 1 or args.jobs < 1:
        print("run_experiments: --trials and --jobs must be >= 1", file=sys.stderr)
        return 2
    if not 0 <= args.domain_base <= 232 - args.jobs:
        print(f"run_experiments: --domain-base must be in 0..{232 - args.jobs} (Fast DDS domain ids "
              "go up to 232)", file=sys.stderr)
        return 2
    out = Path(args.out).resolve() if args.out else _default_out(args.engine)
    bringup = _bringup_script()
    experiments = P.EXPERIMENTS if args.experiment == "all" else (args.experiment,)
    missing = [c for c in args.controllers if controller_spec(c).needs_policy and not _policy_exists(c)]
    if missing and not args.report_only:
        print(f"run_experiments: no trained policy for {', '.join(missing)} "
              f"(src/policy_node/policies/<name>/policy.pt); train with scripts/train_policy.py "
              f"or leave them out of --controllers", file=sys.stderr)
        return 2
    settings = P.ProtocolSettings.reduced() if args.reduced else P.PAPER
    if args.ccmpc_params:
        from go2_bringup.cli import ccmpc_params_problem  # noqa: PLC0415

        problem = ccmpc_params_problem(Path(args.ccmpc_params))
        if problem:
            print(f"run_experiments: --ccmpc-params: {problem}", file=sys.stderr)
            return 2
        settings = dataclasses.replace(settings, ccmpc_params=str(Path(args.ccmpc_params).resolve()))
    if args.engine != ENGINES[0]:
        settings = dataclasses.replace(settings, engine=args.engine)
    failed_runs = 0
    if not args.report_only:
        from tqdm import tqdm  # noqa: PLC0415

        for experiment in experiments:
            chains = P.chains_for(experiment, args.controllers, args.trials, args.seed, settings)
            total = sum(len(stage) for chain in chains for stage in chain)
            bar = tqdm(total=total, desc=experiment, unit="trial", dynamic_ncols=True)
            counts = {"ok": 0, "fell": 0, "error": 0, "reused": 0}

            def on_done(spec, rec, reused, bar=bar, counts=counts):
                counts["reused" if reused else ("error" if rec.get("status") != "ok" else
                                                ("fell" if rec.get("fell") else "ok"))] += 1
                bar.update(1)
                bar.set_postfix(counts)
                if rec.get("status") != "ok" and not reused:
                    bar.write(f"trial {spec.trial_id} FAILED TO RUN: {rec.get('error')} "
                              f"(log: {runner.TrialPaths.of(out, spec).log})")

            def on_skip(n, bar=bar):
                bar.total -= n
                bar.refresh()

            started = time.monotonic()
            runner.run_chains(chains, out, jobs=args.jobs, on_done=on_done, on_skip_levels=on_skip,
                              trial_fn=lambda spec, o, slot: runner.run_trial(
                                  spec, o, slot, bringup=bringup, record_bag=not args.no_bags,
                                  domain_base=args.domain_base, sched=args.sched))
            bar.close()
            failed_runs += counts["error"]
            print(f"{experiment}: {counts} in {time.monotonic() - started:.0f} s")
    for experiment in experiments:
        for path in R.write_experiment_report(out, experiment):
            print(f"  wrote {path.relative_to(out.parent) if out.parent in path.parents else path}")
    from go2_bringup.experiments.paper import write_report  # noqa: PLC0415

    print(f"  wrote {write_report(out)}")
    return 1 if failed_runs else 0


def _default_out(engine: str) -> Path:
    """``results``, or for the second engine the folder REPORT.md reads it from."""
    from go2_bringup.experiments.paper import PYBULLET_SUBDIR  # noqa: PLC0415

    results = Path("results").resolve()
    return results if engine == ENGINES[0] else results / PYBULLET_SUBDIR


def _repo_root() -> Path:
    import os  # noqa: PLC0415

    root = os.environ.get("GO2_REPO_ROOT")
    return Path(root) if root else Path.cwd()


def _bringup_script() -> Path:
    return _repo_root() / "scripts" / "bringup.py"


def _policy_exists(controller: str) -> bool:
    from go2_bringup.cli import trained_policy  # noqa: PLC0415 (rclpy: only when run)

    return trained_policy(controller_spec(controller).variant) is not None
