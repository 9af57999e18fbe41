#!/usr/bin/env python3
"""Profile every node of a running stack with py-spy: where each node's Python thread spends its time.

    python3 scripts/profile_stack.py [--controller ours] [--mode lockstep] [--seconds 10]

Starts ``bringup.py`` (flat, 0.5 m/s), waits until the robot walks, then samples each
node process with ``py-spy record --idle`` for ``--seconds`` (all nodes at once, at
``--rate`` Hz; py-spy stops a node for each sample, ~0.1 ms: reading a running
process gave inconsistent stacks).  For each node it prints the share of samples
per leaf line ("self") and per function on the stack ("total"), with the waits
(the lean wait of ``tick_node``, sleeps) counted apart, so that the busy share is
what the node computes.  Output under ``--out`` (default ``runs/profile_stack/``):

Run it on a machine that is not saturated (pause other jobs): py-spy's sampler needs
a CPU of its own, and on a full 2-core machine it runs mostly while the nodes wait, so
its samples are biased towards the waits.

* ``<node>.txt``: collapsed stacks (``frame;frame;... count``), for speedscope.app
  ("Import") or ``flamegraph.pl``;
* ``profile.json``: the tables; ``summary.json``: the run's summary (with each node's
  CPU per tick, ``node_cpu_detail``).

py-spy sees the Python threads only: DDS's own threads (message delivery) show in
the node's CPU figures of the summary, not here.  It needs ptrace rights over the
nodes (root, or ``kernel.yama.ptrace_scope=0``).
"""

from __future__ import annotations

import argparse
import collections
import json
import linecache
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402

#: Node name -> the executable path fragment of its process.
NODE_PROCESSES = {"bridge": "lib/sim_bridge_node/sim_bridge_node",
                  "estimator": "lib/state_estimator_node/state_estimator_node",
                  "ccmpc": "lib/ccmpc_node/ccmpc_node", "policy": "lib/policy_node/policy_node"}
#: A leaf frame whose source line calls one of these is the thread waiting (or being woken).
WAIT_CALLS = re.compile(r"\b(wait|sleep|select|poll|wait_for_all_acked)\(")
_FRAME = re.compile(r"^(?P<func>.+?) \((?P<where>[^()]*)\)$")


def parse_collapsed(text: str) -> list[tuple[list[str], int]]:
    """Lines ``frame;frame;...;leaf count`` -> [(frames, count)]; malformed lines are skipped."""
    stacks = []
    for line in text.splitlines():
        stack, _, count = line.rpartition(" ")
        if stack and count.isdigit():
            stacks.append((stack.split(";"), int(count)))
    return stacks


def _is_wait(frame: str) -> bool:
    """Whether the leaf ``frame`` ("func (/full/path.py:line)") is a line that waits."""
    match = _FRAME.match(frame.strip())
    if not match:
        return False
    path, _, line = match.group("where").rpartition(":")
    return bool(line.isdigit() and WAIT_CALLS.search(linecache.getline(path, int(line))))


def _short(frame: str) -> str:
    """``func (/long/path/pkg/module.py:12)`` -> ``func (pkg/module.py:12)``."""
    match = _FRAME.match(frame.strip())
    if not match:
        return frame.strip()
    parts = Path(match.group("where")).parts
    return f"{match.group('func')} ({'/'.join(parts[-2:])})"


def summarize_stacks(stacks: list[tuple[list[str], int]], top: int = 15) -> dict:
    """Shares of the samples: waiting, busy, and the ``top`` busy leaf lines and functions.

    ``self``: the leaf frame (the line executing); ``total``: every function on the
    stack (each counted once per sample).  Shares are of the busy samples, in %."""
    total = sum(count for _, count in stacks)
    busy = [(frames, count) for frames, count in stacks if frames and not _is_wait(frames[-1])]
    busy_total = sum(count for _, count in busy)
    leaf, inclusive = collections.Counter(), collections.Counter()
    for frames, count in busy:
        leaf[_short(frames[-1])] += count
        seen = set()
        for frame in frames:
            name = _short(frame).rsplit(":", 1)[0] + ")"
            if name not in seen:
                seen.add(name)
                inclusive[name] += count

    def shares(counter):
        return [{"frame": name, "pct": round(100.0 * c / busy_total, 1)} for name, c in counter.most_common(top)]

    return {"samples": total, "busy_pct": round(100.0 * busy_total / total, 1) if total else None,
            "self": shares(leaf) if busy_total else [], "total": shares(inclusive) if busy_total else []}


def thread_cpu_seconds(pid: int) -> dict[str, float]:
    """CPU seconds (user + system) per thread name of process ``pid`` (Linux /proc; threads of
    the same name are summed: Fast DDS names its receive threads ``dds.udp.*``, ``dds.shm.*``)."""
    ticks_per_s = os.sysconf("SC_CLK_TCK")
    usage: collections.Counter = collections.Counter()
    for task in Path(f"/proc/{pid}/task").glob("*"):
        try:
            comm = (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        name = "main" if task.name == str(pid) else re.sub(r"[.\d]+$", "", comm) or comm
        usage[name] += (int(fields[11]) + int(fields[12])) / ticks_per_s
    return dict(usage)


def _node_pids() -> dict[str, int]:
    out = subprocess.run(["ps", "-eo", "pid=,args="], capture_output=True, text=True).stdout
    pids = {}
    for line in out.splitlines():
        pid, _, cmd = line.strip().partition(" ")
        for name, fragment in NODE_PROCESSES.items():
            if fragment in cmd and "py-spy" not in cmd:
                pids.setdefault(name, int(pid))
    return pids


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="ours")
    parser.add_argument("--mode", default="lockstep", choices=("lockstep", "realtime"))
    parser.add_argument("--seconds", type=float, default=10.0, help="wall seconds sampled")
    parser.add_argument("--rate", type=int, default=250, help="samples per second and node")
    parser.add_argument("--settle", type=float, default=3.0,
                        help="wall seconds between the start of locomotion and the sampling")
    parser.add_argument("--top", type=int, default=15)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    if args.seconds <= 0 or args.rate <= 0 or args.settle < 0:
        parser.error("--seconds and --rate must be > 0, --settle >= 0")
    project_env.ensure_environment()
    py_spy = shutil.which("py-spy") or str(Path(sys.executable).with_name("py-spy"))
    if not Path(py_spy).exists():
        print("profile_stack: py-spy is missing (it is in requirements/base.lock; rerun the setup)",
              file=sys.stderr)
        return 1
    root = Path(__file__).resolve().parent.parent
    out = Path(args.out) if args.out else root / "runs" / "profile_stack"
    out.mkdir(parents=True, exist_ok=True)
    # Long enough for the start-up, the settling and the sampling, at a slow real-time factor.
    duration = 4.0 * (args.settle + args.seconds) + 10.0
    log_path = out / "bringup.log"
    cmd = [sys.executable, str(root / "scripts" / "bringup.py"), "--controller", args.controller,
           "--mode", args.mode, "--duration", f"{duration:g}", "--summary", str(out / "summary.json"),
           # A process per node: py-spy samples processes (the default composes bridge and LLC).
           "--compose", "none"]
    with open(log_path, "w") as log:
        bringup = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        try:
            deadline = time.monotonic() + 120.0
            while "-> LOCOMOTION" not in log_path.read_text():
                if bringup.poll() is not None or time.monotonic() > deadline:
                    print(f"profile_stack: the stack did not start walking (see {log_path})", file=sys.stderr)
                    return 1
                time.sleep(0.5)
            time.sleep(args.settle)
            pids = _node_pids()
            threads_before = {name: thread_cpu_seconds(pid) for name, pid in pids.items()}
            wall_before = time.monotonic()
            spies = {name: subprocess.Popen(
                [py_spy, "record", "--pid", str(pid), "--duration", f"{args.seconds:g}", "--rate",
                 str(args.rate), "--idle", "--full-filenames", "--format", "raw", "--output",
                 str(out / f"{name}.txt")], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                for name, pid in pids.items()}
            errors = {name: spy.communicate()[1] for name, spy in spies.items()}
            wall = time.monotonic() - wall_before
            threads = {}
            for name, pid in pids.items():
                after = thread_cpu_seconds(pid)
                threads[name] = {thread: round((after[thread] - threads_before[name].get(thread, 0.0)) / wall, 3)
                                 for thread in after}
        finally:
            bringup.terminate()  # SIGTERM: bringup stops the nodes and writes the summary
            bringup.wait(timeout=60)
    report = {"controller": args.controller, "mode": args.mode, "seconds": args.seconds, "rate": args.rate,
              "nodes": {}}
    for name in pids:
        path = out / f"{name}.txt"
        if not path.exists():
            print(f"profile_stack: no profile of {name}: {errors[name].strip()[-300:]}", file=sys.stderr)
            continue
        report["nodes"][name] = summarize_stacks(parse_collapsed(path.read_text()), args.top)
        report["nodes"][name]["thread_cores"] = dict(sorted(threads.get(name, {}).items(),
                                                            key=lambda item: -item[1]))
    if (out / "summary.json").exists():
        detail = json.loads((out / "summary.json").read_text()).get("node_cpu_detail") or {}
        for name, item in report["nodes"].items():
            item["cpu"] = detail.get(name)
    (out / "profile.json").write_text(json.dumps(report, indent=2) + "\n")
    for name, item in report["nodes"].items():
        cpu = item.get("cpu") or {}
        print(f"\n## {name}: {item['samples']} samples, busy {item['busy_pct']} %"
              + (f", {cpu.get('ms_per_tick_mean')} ms CPU per tick" if cpu else ""))
        print("  cores per thread: " + ", ".join(f"{t} {c:.3f}" for t, c in item["thread_cores"].items() if c > 0))
        for row in item["self"]:
            print(f"  {row['pct']:5.1f} %  {row['frame']}")
    print(f"\ncollapsed stacks and profile.json in {out}")
    return 0 if report["nodes"] else 1


if __name__ == "__main__":
    sys.exit(main())
