"""Real-time (SCHED_FIFO) scheduling of a node process, as on a robot's control computer.

Why: in ``--mode realtime`` every 500 Hz hop (bridge -> estimator/LLC -> bridge)
must happen within its 2 ms tick.  Under the default scheduler (CFS), even with
negative niceness, a woken control process waits behind whatever else holds
the CPU for a scheduler slice (several ms on a busy 2-core machine); with
SCHED_FIFO it preempts every normal process at once.  Real robot stacks run
their control loops this way (ros2_control, legged_control: SCHED_FIFO on a
PREEMPT_RT kernel).

``GO2_RT_PRIORITY=<1..99>`` in a node's environment (``bringup.py --mode
realtime`` sets it per node) makes ``apply_from_env`` switch *every thread* of
the process -- the interpreter's and the DDS threads that deliver its messages
-- to SCHED_FIFO at that priority.  It is called once the node is initialised,
so that loading (imports, TorchScript, pinocchio) still runs at normal
priority and cannot starve the rest of the start-up.  Linux only; needs root or
CAP_SYS_NICE (else: a warning, and the node runs at normal priority).  The
kernel's RT throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % by
default) keeps a runaway FIFO thread from locking the machine up.

``GO2_CPU_AFFINITY=<cpus>`` (``bringup.py --cpu-affinity auto`` sets it in realtime
mode) pins every thread of the node to those CPUs, at the same moment
(``apply_affinity_from_env``).  Why: on the 2-core development VM, with the MPC
alone on one CPU and the bridge and the estimator/LLC on the other, 0.4-8.2 %
(median 1.2) of the MPC outputs came late, against 1.7-47 % (median 22) with the
kernel free to move them (11 realtime runs each, alternating, ``ours``, 20 s).
"""

from __future__ import annotations

import os
from typing import Callable

#: Environment variable holding the SCHED_FIFO priority of a node process.
RT_PRIORITY_ENV = "GO2_RT_PRIORITY"
#: Environment variable holding the CPUs a node process runs on ("1", "0,2", "0-3").
CPU_AFFINITY_ENV = "GO2_CPU_AFFINITY"


class RealtimeError(ValueError):
    """A malformed ``GO2_RT_PRIORITY``."""


def parse_priority(text: str | None) -> int | None:
    """The priority in ``text`` (None or empty: no real-time scheduling); 1..99 or RealtimeError."""
    if text is None or not text.strip():
        return None
    try:
        priority = int(text)
    except ValueError:
        raise RealtimeError(f"{RT_PRIORITY_ENV}={text!r} is not an integer") from None
    if not 1 <= priority <= 99:
        raise RealtimeError(f"{RT_PRIORITY_ENV}={priority} is outside SCHED_FIFO's 1..99")
    return priority


def parse_cpus(text: str | None) -> frozenset[int] | None:
    """The CPUs in ``text`` ("1", "0,2", "0-3"; None or empty: no pinning), or RealtimeError."""
    if text is None or not text.strip():
        return None
    cpus: set[int] = set()
    try:
        for part in text.split(","):
            first, dash, last = part.strip().partition("-")
            lo, hi = int(first), int(last) if dash else int(first)
            if lo < 0 or hi < lo:
                raise ValueError
            cpus.update(range(lo, hi + 1))
    except ValueError:
        raise RealtimeError(f"{CPU_AFFINITY_ENV}={text!r} is not a CPU list like 1 or 0,2 or 0-3") from None
    return frozenset(cpus)


def for_each_thread(pid: int, apply: Callable[[int], None]) -> int:
    """``apply(tid)`` for every thread of process ``pid`` (one that ended meanwhile is
    skipped); return how many it was applied to."""
    count = 0
    for tid in sorted(int(t) for t in os.listdir(f"/proc/{pid}/task")):
        try:
            apply(tid)
        except ProcessLookupError:
            continue
        count += 1
    return count


def set_affinity_process(pid: int, cpus: frozenset[int] | set[int]) -> int:
    """Pin every thread of process ``pid`` to ``cpus`` (threads it starts later inherit
    it); return how many.  Raises OSError (e.g. a CPU this process may not use)."""
    return for_each_thread(pid, lambda tid: os.sched_setaffinity(tid, cpus))


def apply_affinity_from_env(log: Callable[[str], None], warn: Callable[[str], None],
                            environ: dict | None = None) -> frozenset[int] | None:
    """Apply ``GO2_CPU_AFFINITY`` if set; return the CPUs applied, or None.

    Never raises: a bad value or a CPU that is not available is reported with
    ``warn`` and the process keeps the CPUs it had."""
    environ = os.environ if environ is None else environ
    try:
        cpus = parse_cpus(environ.get(CPU_AFFINITY_ENV))
    except RealtimeError as exc:
        warn(f"{exc}; not pinned")
        return None
    if cpus is None:
        return None
    if not hasattr(os, "sched_setaffinity"):
        warn(f"{CPU_AFFINITY_ENV}: CPU affinity is not available on this OS; not pinned")
        return None
    allowed = os.sched_getaffinity(0)
    if not cpus <= allowed:
        warn(f"{CPU_AFFINITY_ENV}={environ[CPU_AFFINITY_ENV]}: CPU(s) {sorted(cpus - allowed)} not available "
             f"to this process (it may use {sorted(allowed)}); not pinned")
        return None
    try:
        threads = set_affinity_process(os.getpid(), cpus)
    except OSError as exc:
        warn(f"{CPU_AFFINITY_ENV}: cannot pin to CPU(s) {sorted(cpus)} ({exc}); not pinned")
        return None
    log(f"pinned to CPU(s) {sorted(cpus)} ({threads} threads)")
    return cpus


def set_fifo_process(pid: int, priority: int) -> int:
    """SCHED_FIFO at ``priority`` for every thread of process ``pid`` (threads it starts
    later inherit it); return how many.

    Raises PermissionError (no root / CAP_SYS_NICE) or OSError (no such policy)."""
    param = os.sched_param(priority)
    return for_each_thread(pid, lambda tid: os.sched_setscheduler(tid, os.SCHED_FIFO, param))


def apply_from_env(log: Callable[[str], None], warn: Callable[[str], None],
                   environ: dict | None = None) -> int | None:
    """Apply ``GO2_RT_PRIORITY`` if set; return the priority applied, or None.

    Never raises: a bad value or a missing privilege is reported with ``warn`` and
    the process stays at normal priority."""
    environ = os.environ if environ is None else environ
    try:
        priority = parse_priority(environ.get(RT_PRIORITY_ENV))
    except RealtimeError as exc:
        warn(f"{exc}; running at normal priority")
        return None
    if priority is None:
        return None
    if not hasattr(os, "sched_setscheduler"):
        warn(f"{RT_PRIORITY_ENV}: SCHED_FIFO is not available on this OS; running at normal priority")
        return None
    try:
        threads = set_fifo_process(os.getpid(), priority)
    except PermissionError:
        warn(f"{RT_PRIORITY_ENV}={priority}: SCHED_FIFO needs root or CAP_SYS_NICE; "
             "running at normal priority")
        return None
    except OSError as exc:
        warn(f"{RT_PRIORITY_ENV}={priority}: cannot set SCHED_FIFO ({exc}); running at normal priority")
        return None
    log(f"SCHED_FIFO priority {priority} on {threads} threads")
    return priority


def freeze_garbage_collector() -> tuple[int, float]:
    """Collect once, then move every object alive to the collector's permanent generation
    (``gc.freeze``); return (objects frozen, ms the collection took).

    Why: a node process holds ~3e5 long-lived objects once loaded (torch, pinocchio,
    rclpy, numpy), and a full collection walks them all: 95-330 ms on the development VM
    (a training run beside it), which would stop a 500 Hz node for 50-150 ticks.  The ticks allocate few tracked
    objects (3 young-generation collections in a 20 s run, 2026-12-25), so such a full
    collection comes after minutes, not seconds: a hazard of long runs on a robot, not of
    the 20 s tests.  Frozen, the loaded objects are never walked again; what the ticks
    allocate is still collected.  A node calls this once its loading is over, before its
    control loop; it logs the collections of its loop at exit."""
    import gc  # noqa: PLC0415
    import time  # noqa: PLC0415

    start = time.perf_counter()
    gc.collect()
    elapsed_ms = 1e3 * (time.perf_counter() - start)
    gc.freeze()
    return gc.get_freeze_count(), elapsed_ms


#: The speed probe's median on the development VM at its usual speed, ms.
SPEED_PROBE_NOMINAL_MS = 1.35
#: Above this the machine is too slow for the realtime stack: 500 Hz ticks miss most
#: deadlines (seen at 3.7-5.4 ms, 2026-12-21; at 1.35-2.3 ms the stack mostly keeps them).
SPEED_PROBE_REALTIME_LIMIT_MS = 3.0


def speed_probe_ms(repeats: int = 25) -> float:
    """Median wall time of a fixed workload (2000 small numpy dot products and float adds,
    ~1.35 ms on the development VM at its usual speed), ms.  A VM's speed changes from
    minute to minute without any steal reported (docs/realtime.md), so realtime
    measurements record it beside their results."""
    import statistics  # noqa: PLC0415
    import time  # noqa: PLC0415

    import numpy as np  # noqa: PLC0415

    vector = np.arange(12.0)
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        total = 0.0
        for i in range(2000):
            total += float(np.dot(vector, vector)) * 1e-9 + i
        times.append(1e3 * (time.perf_counter() - start))
        time.sleep(0.02)
    return round(statistics.median(times), 3)

