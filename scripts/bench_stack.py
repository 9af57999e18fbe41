#!/usr/bin/env python3
"""Benchmark the full stack: ``python3 scripts/bench_stack.py [--runs 3] [--duration 20]``.

Runs ``bringup.py`` (controller ``ours`` by default, flat, 0.5 m/s) ``--runs`` times
in each configuration asked for (``--configs``, default: lockstep and realtime, each
with ``none`` and ``fifo`` scheduling) and prints, per run and then as median / max
over the runs of a configuration:

* lockstep: the real-time factor (sim time / wall time of the run);
* realtime: the deadline misses, in % of the ticks (the bridge's for its own counts, the
  estimator's for the MPC and the policy) -- ``/lowcmd`` late (the
  LLC did not answer a tick before the bridge stepped), MPC output late (the LLC's
  tick k had no MPC output of tick k - 2 yet), policy action late, and bridge
  overruns (a physics step that began after its wall-clock deadline) -- plus whether
  the robot fell and its vx RMSE;
* both: the CPU time the hypervisor took from this VM during the run ("steal", in %
  of the machine's CPU time, from /proc/stat; Linux only), and the machine's speed
  just before the run ("probe ms": the median time of a fixed piece of single-threaded
  Python and small-array numpy work, the kind of work every node does per tick).
  Realtime figures on a shared VM swing with both.  On the 2-core development VM,
  idle, the probe's 10-second medians went from 1.35 to 2.27 ms within a minute, on
  both CPUs at once, with no steal time reported: in its slow phases everything the
  stack runs takes ~1.7x as long, and realtime deadlines are missed.

A configuration is ``MODE:SCHED`` or ``MODE:SCHED:GROUPS``, GROUPS being bringup's
``--compose`` value with ``/`` between groups (e.g. ``realtime:fifo:none`` for a process per
node; without GROUPS, bringup's default); a composed process's
shared threads (DDS, its main thread) count among the four nodes' cores.

Targets: the four nodes together <= 1.0 core at 500 Hz (aim <= 0.7); lockstep real-time
factor >= 1.5; realtime MPC and
LLC misses <= 1 % over a 20 s run.  Each run's summary JSON is kept under
``--out`` (default ``runs/bench_stack/``).  The runs use the machine alone: other
load changes the realtime figures a lot (lockstep results do not change, only
their speed).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402

#: The stack's node processes (their CPU is reported; the recorder's and the monitor's not).
NODES = ("bridge", "estimator", "ccmpc", "policy")
CONFIGS = ("lockstep:none", "lockstep:fifo", "realtime:none", "realtime:fifo")
#: Columns of a realtime run: (label, key of deadline_misses_detail).
MISS_COLUMNS = (("LLC late %", "lowcmd_late_pct"), ("MPC late %", "mpc_late_pct"),
                ("policy late %", "policy_late_pct"), ("bridge overruns %", "bridge_overruns_pct"))


def _cpu_times() -> tuple[int, int] | None:
    """(steal, total) jiffies of all CPUs from /proc/stat, or None where there is none."""
    try:
        fields = Path("/proc/stat").read_text().splitlines()[0].split()
    except OSError:
        return None
    values = [int(v) for v in fields[1:9]]  # user nice system idle iowait irq softirq steal
    return values[7], sum(values)


def _steal_pct(before: tuple[int, int] | None, after: tuple[int, int] | None) -> float | None:
    if before is None or after is None or after[1] <= before[1]:
        return None
    return round(100.0 * (after[0] - before[0]) / (after[1] - before[1]), 2)


def _run(root: Path, out: Path, config: str, index: int, args) -> dict:
    mode, sched, compose = _parse_config(config)
    stem = config.replace(":", "_").replace("+", "-").replace("/", "_")
    summary = out / f"{stem}_{index}.json"
    summary.unlink(missing_ok=True)
    cmd = [sys.executable, str(root / "scripts" / "bringup.py"), "--controller", args.controller,
           "--mode", mode, "--sched", sched, "--duration", f"{args.duration:g}",
           "--summary", str(summary)] + (["--compose", compose.replace("/", ",")] if compose else [])
    log = out / f"{stem}_{index}.log"
    from go2_common.realtime import speed_probe_ms  # noqa: PLC0415  (after the set-up)

    probe_ms = speed_probe_ms()
    cpu_before = _cpu_times()
    with open(log, "w") as handle:
        code = subprocess.run(cmd, stdout=handle, stderr=subprocess.STDOUT).returncode
    steal = _steal_pct(cpu_before, _cpu_times())
    if not summary.exists():
        return {"error": f"bringup exit {code}, no summary (log: {log})", "steal_pct": steal,
                "probe_ms": probe_ms}
    data = json.loads(summary.read_text())
    detail = data.get("deadline_misses_detail") or {}
    llc_ticks = detail.get("llc_ticks") or detail.get("ticks") or 0  # the estimator counts it
    if llc_ticks and "policy_late" in detail:
        detail["policy_late_pct"] = round(100.0 * detail["policy_late"] / llc_ticks, 3)
    cores = data.get("node_cpu_cores") or {}
    # The four nodes, and a composed process's shared threads ("bridge+estimator").
    nodes = {name: cores[name] for name in cores
             if name in NODES or (set(name.split("+")) <= set(NODES) and "+" in name)}
    return {"fell": data.get("fell"), "rmse_vx": data.get("rmse_vx"), "rtf": data.get("rtf"),
            "cpu_s_total": round(sum((data.get("cpu_s") or {}).values()), 1),
            "node_cpu_cores": nodes, "cores_total": round(sum(nodes.values()), 3) if nodes else None,
            "node_cpu_detail": {name: (data.get("node_cpu_detail") or {}).get(name) for name in nodes},
            "steal_pct": steal, "probe_ms": probe_ms, **detail}


def _parse_config(config: str) -> tuple[str, str, str]:
    """``MODE:SCHED[:GROUPS]`` -> (mode, sched, groups or ""); ValueError if malformed."""
    mode, _, rest = config.partition(":")
    sched, _, compose = rest.partition(":")
    if mode not in ("lockstep", "realtime") or sched not in ("none", "nice", "fifo"):
        raise ValueError(f"bad configuration {config!r}: MODE lockstep|realtime, SCHED none|nice|fifo, "
                         "then optionally :GROUPS (bringup's --compose, e.g. bridge+estimator)")
    return mode, sched, compose


def _fmt(value) -> str:
    if value is None:
        return "-"
    return f"{value:.3f}" if isinstance(value, float) else str(value)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3, help="runs per configuration")
    parser.add_argument("--duration", type=float, default=20.0, help="sim seconds per run")
    parser.add_argument("--controller", default="ours")
    parser.add_argument("--configs", default=",".join(CONFIGS),
                        help=f"comma-separated MODE:SCHED[:GROUPS] items, GROUPS as bringup's --compose "
                             f"with / between groups (default {','.join(CONFIGS)})")
    parser.add_argument("--out", default=None, help="folder for the summaries and logs")
    args = parser.parse_args()
    project_env.ensure_environment()
    configs = [c.strip() for c in args.configs.split(",") if c.strip()]
    for config in configs:
        try:
            _parse_config(config)
        except ValueError as exc:
            parser.error(str(exc))
    if args.runs < 1 or args.duration <= 0:
        parser.error("--runs must be >= 1 and --duration > 0")
    root = Path(__file__).resolve().parent.parent
    out = Path(args.out) if args.out else root / "runs" / "bench_stack"
    out.mkdir(parents=True, exist_ok=True)
    results: dict[str, list[dict]] = {}
    # Alternate the configurations run by run: the VM's speed drifts over minutes, so
    # only runs close in time compare.
    for index in range(args.runs):
        for config in configs:
            result = _run(root, out, config, index, args)
            results.setdefault(config, []).append(result)
            print(json.dumps({"config": config, "run": index, **result}), flush=True)
    print(f"\n{args.controller}, {args.duration:g} s per run, {args.runs} runs: median / max")
    header = (["config", "falls", "vx RMSE", "RTF", "cores (4 nodes)"] + [label for label, _ in MISS_COLUMNS]
              + ["steal %", "probe ms"])
    print(" | ".join(header))
    for config, runs in results.items():
        ok = [r for r in runs if "error" not in r]
        row = [config, f"{sum(bool(r.get('fell')) for r in ok)}/{len(runs)}"]
        for key in ["rmse_vx", "rtf", "cores_total"] + [key for _, key in MISS_COLUMNS] + ["steal_pct", "probe_ms"]:
            values = [r[key] for r in (runs if key in ("steal_pct", "probe_ms") else ok)
                      if isinstance(r.get(key), (int, float))]
            row.append(f"{_fmt(statistics.median(values))} / {_fmt(max(values))}" if values else "-")
        print(" | ".join(row))
    print("\nCPU per node: cores p50 / p99 over 0.5 s windows, ms of CPU per 2 ms tick p50 / p99 "
          "(medians over the runs)")
    for config, runs in results.items():
        for name in sorted({n for r in runs for n in (r.get("node_cpu_detail") or {})}):
            details = [d for r in runs if (d := (r.get("node_cpu_detail") or {}).get(name))]
            if not details:
                continue
            cells = [_fmt(statistics.median(v)) if (v := [d[key] for d in details if d.get(key) is not None])
                     else "-" for key in ("cores_p50", "cores_p99", "ms_per_tick_p50", "ms_per_tick_p99")]
            print(f"{config} {name}: cores {cells[0]} / {cells[1]}, ms per tick {cells[2]} / {cells[3]}")
    return 0 if all("error" not in r for runs in results.values() for r in runs) else 1


if __name__ == "__main__":
    sys.exit(main())
