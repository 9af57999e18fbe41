"""Start node executables as child processes, stream their logs, stop them cleanly.

A small replacement for ``ros2 launch`` (no launch wheel exists): each node runs
in its own process group, its output lines are printed with a ``[name]``
prefix, a node that exits unexpectedly is reported, and ``stop_all`` sends
SIGINT, then SIGTERM, then SIGKILL, so no process is left behind.
"""

from __future__ import annotations

import dataclasses
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import TextIO

from go2_bringup.container import THREAD_NAME_PREFIX
from go2_common.realtime import CPU_AFFINITY_ENV, RT_PRIORITY_ENV, set_fifo_process


class LaunchError(RuntimeError):
    """A node could not be started (missing executable, bad parameter file)."""


def _parent_death_signal():
    """A ``preexec_fn`` that makes the child get SIGTERM when its parent dies (Linux
    ``prctl(PR_SET_PDEATHSIG)``), or None where that is not available.

    The nodes run in their own sessions (so that a terminal's Ctrl-C reaches only the
    bringup, which then stops them in order); without this a bringup killed by
    SIGKILL or a crash would leave them running, still answering on the ROS domain."""
    try:
        import ctypes  # noqa: PLC0415

        prctl = ctypes.CDLL(None, use_errno=True).prctl  # looked up here, not in the child
    except (OSError, AttributeError):
        return None
    pr_set_pdeathsig, sigterm = 1, int(signal.SIGTERM)

    def preexec() -> None:
        prctl(pr_set_pdeathsig, sigterm)

    return preexec


PARENT_DEATH_SIGNAL = _parent_death_signal()


@dataclasses.dataclass
class NodeSpec:
    name: str  #: log prefix, e.g. "bridge"
    package: str
    executable: str
    params_file: Path | None = None
    params: dict = dataclasses.field(default_factory=dict)  #: -p name:=value overrides
    #: More parameter files after ``params_file`` (ROS applies them in order, so their
    #: values win), e.g. a CCMPC ablation.
    extra_params_files: tuple[Path, ...] = ()
    #: Scheduling niceness of the process (-20 highest .. 19 lowest; < 0 needs root or
    #: CAP_SYS_NICE, else it is left at 0 with a warning).
    nice: int = 0
    #: SCHED_FIFO priority (1..99) the node switches to once initialised, passed as
    #: ``GO2_RT_PRIORITY`` (see ``go2_common.realtime``); None: normal scheduling.
    rt_priority: int | None = None
    #: CPUs the node pins itself to once initialised, passed as ``GO2_CPU_AFFINITY``
    #: (see ``go2_common.realtime``); None: wherever the kernel puts it.
    cpus: tuple[int, ...] | None = None
    #: ROS namespace of the node (``-r __ns:=``); "/" is none.
    namespace: str = "/"
    #: Topic remaps, ``{from: to}`` (``-r from:=to``; relative names are in ``namespace``).
    remaps: dict = dataclasses.field(default_factory=dict)


def find_executable(package: str, executable: str) -> Path:
    """``<prefix>/lib/<package>/<executable>`` over AMENT_PREFIX_PATH (how ``ros2 run`` finds it)."""
    for prefix in filter(None, os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep)):
        candidate = Path(prefix) / "lib" / package / executable
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    raise LaunchError(f"no executable {package}/{executable} on AMENT_PREFIX_PATH; "
                      "was the workspace built (python3 scripts/bringup.py --setup-only)?")


def _param_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        # Quote so that ROS' YAML parsing keeps it a string (e.g. "flat", "1.0").
        return "'" + value.replace("'", "''") + "'"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_param_value(v) for v in value) + "]"
    return repr(value)


def node_command(spec: NodeSpec) -> list[str]:
    cmd = [str(find_executable(spec.package, spec.executable)), "--ros-args"]
    for path in (spec.params_file, *spec.extra_params_files):
        if path is None:
            continue
        if not path.exists():
            raise LaunchError(f"parameter file {path} does not exist")
        cmd += ["--params-file", str(path)]
    for key, value in spec.params.items():
        cmd += ["-p", f"{key}:={_param_value(value)}"]
    if spec.namespace not in ("", "/"):
        cmd += ["-r", f"__ns:={spec.namespace}"]
    for source, target in spec.remaps.items():
        cmd += ["-r", f"{source}:={target}"]
    return cmd


class ProcessGroup:
    """The running nodes of one bringup."""

    def __init__(self, out: TextIO = sys.stdout, log_dir: Path | None = None) -> None:
        self._out = out
        self._lock = threading.Lock()
        self._log_dir = log_dir
        self.procs: dict[str, subprocess.Popen] = {}
        self._threads: list[threading.Thread] = []
        self.expected_exit: set[str] = set()
        self._cpu_seen: dict[str, float] = {}
        #: Composed processes: process name ("bridge+estimator") -> its nodes' names.
        self.composed: dict[str, tuple[str, ...]] = {}
        self._thread_ticks_seen: dict[str, dict[str, int]] = {}

    def start(self, spec: NodeSpec, env: dict | None = None) -> None:
        env = dict(os.environ if env is None else env)
        env.pop(RT_PRIORITY_ENV, None)
        env.pop(CPU_AFFINITY_ENV, None)
        if spec.rt_priority is not None:
            env[RT_PRIORITY_ENV] = str(spec.rt_priority)
        if spec.cpus:
            env[CPU_AFFINITY_ENV] = ",".join(str(c) for c in spec.cpus)
        self.start_command(spec.name, node_command(spec), env, nice=spec.nice)

    def start_composed(self, specs: list[NodeSpec], env: dict | None = None) -> str:
        """Run ``specs`` as threads of one node container (``go2_bringup.container``); return
        the process's name (the nodes' joined by "+", its log prefix).  Each node's name
        maps to that process in ``procs``; ``cpu_seconds`` tells their threads apart."""
        import json  # noqa: PLC0415

        env = dict(os.environ if env is None else env)
        env.pop(RT_PRIORITY_ENV, None)
        env.pop(CPU_AFFINITY_ENV, None)
        entries = [{"name": spec.name, "package": spec.package, "ros_args": node_command(spec)[1:],
                    "rt_priority": spec.rt_priority, "cpus": list(spec.cpus) if spec.cpus else None}
                   for spec in specs]
        name = "+".join(spec.name for spec in specs)
        cmd = [str(find_executable("go2_bringup", "node_container")), json.dumps(entries)]
        self.start_command(name, cmd, env, nice=min(spec.nice for spec in specs))
        proc = self.procs.pop(name)
        for spec in specs:
            self.procs[spec.name] = proc
        self.composed[name] = tuple(spec.name for spec in specs)
        return name

    def start_command(self, name: str, cmd: list[str], env: dict | None = None, nice: int = 0,
                      rt_priority: int | None = None) -> None:
        """Run ``cmd`` as process ``name`` (log prefix), in its own process group.

        ``rt_priority``: SCHED_FIFO from the start, set from here (for a process that
        does not apply ``GO2_RT_PRIORITY`` itself, e.g. the bag recorder)."""
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                                bufsize=1, env=env, start_new_session=True,
                                stdin=subprocess.DEVNULL, preexec_fn=PARENT_DEATH_SIGNAL)
        self.procs[name] = proc
        if nice:
            self._set_nice(name, proc.pid, nice)
        if rt_priority is not None:
            try:
                set_fifo_process(proc.pid, rt_priority)
            except OSError as exc:  # PermissionError included
                with self._lock:
                    self._out.write(f"[launcher] cannot give {name} SCHED_FIFO {rt_priority} "
                                    f"({exc}); it runs at normal priority\n")
        log_file = None
        if self._log_dir is not None:
            self._log_dir.mkdir(parents=True, exist_ok=True)
            log_file = open(self._log_dir / f"{name}.log", "w")
        thread = threading.Thread(target=self._pump, args=(name, proc, log_file), daemon=True)
        thread.start()
        self._threads.append(thread)

    def _set_nice(self, name: str, pid: int, nice: int) -> None:
        # Right after the fork: the interpreter has one thread yet, and the threads it
        # starts later (DDS, executor) inherit its niceness.
        try:
            os.setpriority(os.PRIO_PROCESS, pid, nice)
        except PermissionError:
            with self._lock:
                self._out.write(f"[launcher] cannot set niceness {nice} of {name} (needs root or "
                                "CAP_SYS_NICE); it runs at the default priority\n")
        except ProcessLookupError:
            pass  # exited already; reported by crashed()

    def _pump(self, name: str, proc: subprocess.Popen, log_file) -> None:
        prefix = f"[{name}] "
        for line in proc.stdout:
            with self._lock:
                self._out.write(prefix + line if line.endswith("\n") else prefix + line + "\n")
                self._out.flush()
            if log_file is not None:
                log_file.write(line)
        if log_file is not None:
            log_file.close()

    def crashed(self) -> list[tuple[str, int]]:
        """Nodes that exited although they were not expected to: (name, return code)."""
        expected = [self.procs[name] for name in self.expected_exit if name in self.procs]
        # A node composed with one expected to exit (the bridge) ends with it, cleanly.
        return [(name, proc.returncode) for name, proc in self.procs.items()
                if proc.poll() is not None and name not in self.expected_exit
                and not (proc.returncode == 0 and any(proc is e for e in expected))]

    def cpu_seconds(self) -> dict[str, float]:
        """User + system CPU time used by each node process, s (Linux /proc).

        A node of a composed process counts its own thread (``go2:<name>``); the
        process's other threads (DDS, the main one) count under the process's name
        ("bridge+estimator").  A process that has exited keeps the last value sampled
        while it ran, so call this now and then during the run (``_cpu_seen``).
        """
        ticks_per_s = os.sysconf("SC_CLK_TCK")
        usage = self._cpu_seen
        members = {m for names in self.composed.values() for m in names}
        for name, proc in self.procs.items():
            if name in members:
                continue
            try:
                usage[name] = _cpu_ticks(Path(f"/proc/{proc.pid}/stat")) / ticks_per_s
            except OSError:
                continue
        for name, names in self.composed.items():
            pid = self.procs[names[0]].pid
            try:
                total = _cpu_ticks(Path(f"/proc/{pid}/stat"))
                threads = {}
                for task in Path(f"/proc/{pid}/task").iterdir():
                    try:
                        comm = (task / "comm").read_text().strip()
                        if comm.startswith(THREAD_NAME_PREFIX):
                            threads[comm[len(THREAD_NAME_PREFIX):]] = _cpu_ticks(task / "stat")
                    except OSError:
                        continue  # a thread that ended meanwhile
            except OSError:
                continue
            # A node thread that has ended keeps its last value (its CPU moved into the
            # process's total and must not count as the shared threads').
            # One that has not started yet has used nothing.
            seen = self._thread_ticks_seen.setdefault(name, dict.fromkeys(names, 0))
            seen.update(threads)
            for member in names:
                usage[member] = seen[member] / ticks_per_s
            usage[name] = max(0, total - sum(seen.values())) / ticks_per_s
        return dict(usage)

    def exited(self, name: str) -> bool:
        return self.procs[name].poll() is not None

    def stop_all(self, grace_s: float = 5.0) -> None:
        """SIGTERM every node, again after ``grace_s``, then SIGKILL whatever is left; wait for all.

        SIGTERM, not SIGINT: a running node takes either as Ctrl-C (it logs its
        statistics and shuts down; the recorder closes its bag), but one still importing
        its modules would print a KeyboardInterrupt traceback for SIGINT, while Python's
        default SIGTERM ends it quietly (it has nothing to save yet)."""
        for sig, wait_s in ((signal.SIGTERM, grace_s), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            alive = list({p.pid: p for p in self.procs.values() if p.poll() is None}.values())
            if not alive:
                break
            for proc in alive:
                try:
                    os.killpg(proc.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + wait_s
            for proc in alive:
                try:
                    proc.wait(timeout=max(0.0, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass
        for thread in self._threads:
            thread.join(timeout=2.0)


def _cpu_ticks(stat: Path) -> int:
    """utime + stime of a /proc ``stat`` file (a process's or a thread's), clock ticks."""
    fields = stat.read_text().rsplit(")", 1)[1].split()
    return int(fields[11]) + int(fields[12])
