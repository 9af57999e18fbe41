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
from go2_bringup.experiments import sweep as S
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
    p.add_argument("--ray", nargs="?", const="", default=None, metavar="ADDRESS",
                   help="run the trials on a Ray cluster (docs/cluster.md): ADDRESS of its head, e.g. "
                        "127.0.0.1:6379; without one, a local Ray instance. Each node offers the slots "
                        "it was started with (scripts/ray_node.py --slots); records come back to --out")
    p.add_argument("--sweep", action="append", default=[], metavar="ccmpc.KEY=V1,V2",
                   help="an ablation axis (repeat for a grid): every point runs the protocols with those "
                        "CCMPC parameters (over --ccmpc-params) into <out>/<point>/; SWEEP.md compares "
                        "them. Default --out: results/sweeps/<keys>")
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
    if args.ray is not None and args.jobs != 1:
        print("run_experiments: --jobs is for one machine; with --ray the cluster's slots decide "
              "(scripts/ray_node.py --slots)", file=sys.stderr)
        return 2
    if not 0 <= args.domain_base <= 232 - args.jobs:
        print(f"run_experiments: --domain-base must be in 0..{232 - args.jobs} (Fast DDS domain ids "
              "go up to 232)", file=sys.stderr)
        return 2
    experiments = P.EXPERIMENTS if args.experiment == "all" else (args.experiment,)
    missing = [c for c in args.controllers if controller_spec(c).needs_policy and not _policy_exists(c)]
    if missing and not args.report_only:
        print(f"run_experiments: no trained policy for {', '.join(missing)} "
              f"(src/policy_node/policies/<name>/policy.pt); train with scripts/train_policy.py "
              f"or leave them out of --controllers", file=sys.stderr)
        return 2
    settings = P.ProtocolSettings.reduced() if args.reduced else P.PAPER
    base_params = Path(args.ccmpc_params).resolve() if args.ccmpc_params else None
    if base_params:
        from go2_bringup.cli import ccmpc_params_problem  # noqa: PLC0415

        problem = ccmpc_params_problem(base_params)
        if problem:
            print(f"run_experiments: --ccmpc-params: {problem}", file=sys.stderr)
            return 2
        settings = dataclasses.replace(settings, ccmpc_params=str(base_params))
    if args.engine != ENGINES[0]:
        settings = dataclasses.replace(settings, engine=args.engine)
    # (folder, settings, title) of every run: one, or one per sweep point.
    out_root = Path(args.out).resolve() if args.out else None
    runs = [(out_root or _default_out(args.engine), settings, None)]
    sweep_axes: list[S.SweepAxis] = []
    if args.sweep:
        try:
            sweep_axes = [S.parse_axis(text) for text in args.sweep]
            points = S.grid(sweep_axes)
            root = out_root or _default_out(args.engine) / "sweeps" / "__".join(a.key for a in sweep_axes)
            runs = [(root / pt.name, dataclasses.replace(
                settings, ccmpc_params=str(S.write_point_params(pt, root / pt.name, base_params))), pt.label)
                for pt in points]
        except S.SweepError as exc:
            print(f"run_experiments: {exc}", file=sys.stderr)
            return 2
    failures: list[tuple[str, str]] = []
    if not args.report_only:
        cluster = None
        if args.ray is not None:
            from go2_bringup.experiments import cluster as C  # noqa: PLC0415 (imports Ray)

            try:
                cluster = C.RayTrials(args.ray or None, _repo_root(), record_bag=not args.no_bags,
                                      sched=args.sched)
            except C.ClusterError as exc:
                print(f"run_experiments: --ray: {exc}", file=sys.stderr)
                return 2
            nodes = sorted({s.host + " " + s.node_id[:8] for s in cluster.slots})
            print(f"Ray: {len(cluster.slots)} trial slot(s) on {len(nodes)} node(s): {', '.join(nodes)}")
        try:
            for out, run_settings, title in runs:
                if title:
                    print(f"sweep point {title} -> {out}")
                for experiment in experiments:
                    failures += _run_experiment(experiment, out, run_settings, args, cluster)
        finally:
            if cluster is not None:
                cluster.shutdown()
    for out, _, _ in runs:
        for experiment in experiments:
            for path in R.write_experiment_report(out, experiment):
                print(f"  wrote {path.relative_to(out.parent) if out.parent in path.parents else path}")
        if not sweep_axes:
            from go2_bringup.experiments.paper import write_report  # noqa: PLC0415

            print(f"  wrote {write_report(out)}")
    if sweep_axes:
        for path in S.write_sweep_report(runs[0][0].parent, sweep_axes, points, experiments):
            print(f"  wrote {path}")
    if failures:
        print(f"{len(failures)} trial(s) failed to run (rerun the same command to retry them):")
        for trial_id, error in failures:
            print(f"  {trial_id}: {error}")
    return 1 if failures else 0


def _run_experiment(experiment: str, out: Path, settings: P.ProtocolSettings, args: argparse.Namespace,
                    cluster) -> list[tuple[str, str]]:
    """Run one experiment's chains into ``out``, locally (``--jobs``) or on ``cluster``
    (a ``cluster.RayTrials``); returns ``(trial_id, error)`` of the trials that failed to run."""
    from tqdm import tqdm  # noqa: PLC0415

    chains = P.chains_for(experiment, args.controllers, args.trials, args.seed, settings)
    total = sum(len(stage) for chain in chains for stage in chain)
    bar = tqdm(total=total, desc=experiment, unit="trial", dynamic_ncols=True)
    counts = {"ok": 0, "fell": 0, "error": 0, "reused": 0}
    per_node: dict[str, int] = {}
    failures: list[tuple[str, str]] = []

    def on_done(spec, rec, reused):
        counts["reused" if reused else ("error" if rec.get("status") != "ok" else
                                        ("fell" if rec.get("fell") else "ok"))] += 1
        if cluster is not None and not reused and rec.get("ray_node_id"):
            node = f"{rec.get('ray_node', '?')}:{rec['ray_node_id'][:6]}"
            per_node[node] = per_node.get(node, 0) + 1
        bar.update(1)
        bar.set_postfix({**counts, **per_node})
        if rec.get("status") != "ok" and not reused:
            failures.append((spec.trial_id, str(rec.get("error"))))
            bar.write(f"trial {spec.trial_id} FAILED TO RUN: {rec.get('error')} "
                      f"(log: {runner.TrialPaths.of(out, spec).log})")

    def on_skip(n):
        bar.total -= n
        bar.refresh()

    def on_slot_lost(slot, spec, exc):
        bar.write(f"{exc}; trial {spec.trial_id} goes to another slot")

    if cluster is not None:
        trial_fn, jobs = cluster.run_trial, len(cluster.slots)
    else:
        bringup = _bringup_script()

        def trial_fn(spec, o, slot):
            return runner.run_trial(spec, o, slot, bringup=bringup, record_bag=not args.no_bags,
                                    domain_base=args.domain_base, sched=args.sched)
        jobs = args.jobs
    started = time.monotonic()
    runner.run_chains(chains, out, jobs=jobs, on_done=on_done, on_skip_levels=on_skip,
                      on_slot_lost=on_slot_lost, trial_fn=trial_fn)
    bar.close()
    print(f"{experiment}: {counts}" + (f", per node {per_node}" if per_node else "")
          + f" in {time.monotonic() - started:.0f} s")
    return failures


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
