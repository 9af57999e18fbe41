"""Timing helpers shared by the single-component benchmarks (``bench_estimator.py``,
``bench_ccmpc.py``): per-call wall and CPU time, and a pacer that spaces the calls
like a node woken once per control tick.

Why the pacer: a component timed back-to-back runs with its code and data hot in the
CPU's caches and branch predictors.  In the stack each node does one tick's work and
then waits for the next message, and what ran meanwhile (another process, the idle
loop, the hypervisor) displaces that state.  On the 2-core development VM the
estimator's tick took 2.5x the CPU time when the calls were 2 ms apart instead of
back-to-back (0.18 -> 0.46 ms, nothing else running), which is the cost seen inside
the stack.  So ``--pace-hz 500`` gives the figure that belongs in a CPU budget for
realtime mode.
"""

from __future__ import annotations

import time

import numpy as np


class TickPacer:
    """Waits until the next tick of a fixed-rate schedule (absolute deadlines, so the
    time spent in the timed call does not stretch the period).  ``rate_hz <= 0``: no
    wait (back-to-back calls).  A call that overruns its period restarts the schedule
    from now instead of catching up with calls that have no pause between them."""

    def __init__(self, rate_hz: float) -> None:
        self.period_s = 1.0 / rate_hz if rate_hz > 0 else 0.0
        self._next = time.perf_counter()

    def wait(self) -> None:
        if self.period_s <= 0.0:
            return
        self._next += self.period_s
        delay = self._next - time.perf_counter()
        if delay > 0.0:
            time.sleep(delay)
        else:
            self._next = time.perf_counter()


class CallTimer:
    """Wall time (``perf_counter_ns``) and CPU time of the calling thread
    (``thread_time_ns``: excludes time the thread was preempted) of each timed call."""

    def __init__(self) -> None:
        self.wall_ns: list[int] = []
        self.cpu_ns: list[int] = []
        self._wall0 = self._cpu0 = 0

    def start(self) -> None:
        self._wall0, self._cpu0 = time.perf_counter_ns(), time.thread_time_ns()

    def stop(self) -> None:
        cpu = time.thread_time_ns()
        wall = time.perf_counter_ns()
        self.wall_ns.append(wall - self._wall0)
        self.cpu_ns.append(cpu - self._cpu0)


def stats_us(samples_ns: list[int], prefix: str = "") -> dict[str, float]:
    """Median / p99 / max / mean of ``samples_ns`` in microseconds, keys ``{prefix}median_us`` ..."""
    a = np.asarray(samples_ns, dtype=float) / 1000.0
    return {
        f"{prefix}median_us": round(float(np.median(a)), 2),
        f"{prefix}p99_us": round(float(np.percentile(a, 99)), 2),
        f"{prefix}max_us": round(float(a.max()), 2),
        f"{prefix}mean_us": round(float(a.mean()), 2),
    }
