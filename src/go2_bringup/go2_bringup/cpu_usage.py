"""CPU used by each node during a run: in cores and per control tick, from periodic samples.

Why samples and not one difference: a node's total CPU time includes its start-up
(imports, TorchScript, pinocchio: seconds), which says nothing about what it needs
per tick; and a mean hides the slow phases in which realtime deadlines are missed.
``bringup`` samples every node's user + system time (``ProcessGroup.cpu_seconds``,
10 ms resolution from /proc) with the simulation time every ~0.5 s wall, once the
stack runs; ``report`` turns consecutive samples into windows:

* cores = CPU seconds / wall seconds of the window;
* ms per tick = CPU ms / control ticks simulated in the window (``CONTROL_DT``), so
  that lockstep (ticks as fast as the stack goes) and realtime compare.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from go2_common.constants import CONTROL_DT


@dataclasses.dataclass(frozen=True)
class CpuSample:
    wall_s: float  #: monotonic wall time of the sample, s
    sim_s: float  #: simulation time reached (the monitor's /clock), s
    cpu_s: dict[str, float]  #: user + system CPU time per node process, s


class CpuUsage:
    """Samples of the nodes' CPU time over a run (see the module docstring)."""

    def __init__(self) -> None:
        self.samples: list[CpuSample] = []

    def add(self, wall_s: float, sim_s: float, cpu_s: dict[str, float]) -> None:
        """Add a sample; one whose wall time does not advance is ignored."""
        if self.samples and wall_s <= self.samples[-1].wall_s:
            return
        self.samples.append(CpuSample(float(wall_s), float(sim_s), dict(cpu_s)))

    def report(self) -> dict:
        """``{"node_cpu_cores": {node: cores}, "node_cpu_detail": {node: {...}}}``.

        ``node_cpu_cores`` is each node's mean over the sampled interval; the detail
        holds ``cores_p50/p99`` and ``ms_per_tick_mean/p50/p99`` over the windows
        (windows without simulated ticks, e.g. a stack stuck at start-up, count for
        cores only).  Empty dicts with fewer than two samples."""
        if len(self.samples) < 2:
            return {"node_cpu_cores": {}, "node_cpu_detail": {}}
        first, last = self.samples[0], self.samples[-1]
        names = [n for n in last.cpu_s if n in first.cpu_s]
        cores, detail = {}, {}
        for name in names:
            pairs = [(a, b) for a, b in zip(self.samples[:-1], self.samples[1:])
                     if name in a.cpu_s and name in b.cpu_s]
            window_cores = [(b.cpu_s[name] - a.cpu_s[name]) / (b.wall_s - a.wall_s) for a, b in pairs]
            window_ms = [1e3 * (b.cpu_s[name] - a.cpu_s[name]) / ((b.sim_s - a.sim_s) / CONTROL_DT)
                         for a, b in pairs if b.sim_s > a.sim_s]
            cores[name] = round((last.cpu_s[name] - first.cpu_s[name]) / (last.wall_s - first.wall_s), 3)
            ticks = (last.sim_s - first.sim_s) / CONTROL_DT
            item = {"cores_p50": _pct(window_cores, 50), "cores_p99": _pct(window_cores, 99)}
            if ticks > 0:
                item["ms_per_tick_mean"] = round(1e3 * (last.cpu_s[name] - first.cpu_s[name]) / ticks, 4)
                item["ms_per_tick_p50"] = _pct(window_ms, 50, 4)
                item["ms_per_tick_p99"] = _pct(window_ms, 99, 4)
            detail[name] = item
        return {"node_cpu_cores": cores, "node_cpu_detail": detail}


def _pct(values: list[float], q: float, digits: int = 3) -> float | None:
    return round(float(np.percentile(values, q)), digits) if values else None
