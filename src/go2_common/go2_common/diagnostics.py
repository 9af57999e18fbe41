"""What a node reports on /diagnostics (diagnostic_msgs/DiagnosticArray, once per wall second).

Every node of the stack publishes one ``DiagnosticStatus`` named after its role
(``sim_bridge``, ``state_estimator``, ``ccmpc``, ``policy``) whose key/value pairs
are its counters (``stats``) plus, for the nodes with a 500 Hz or 50 Hz output,
the sim-time window of that output (``first_stamp``/``last_stamp``, s) and, for
the CCMPC, the percentiles of its cycle time.  The run monitor reads its figures
from there (rates, MPC cycle time) instead of subscribing to the 500 Hz topics:
each such subscription costs every publisher and the monitor a DDS delivery per
tick (docs/performance.md).  ``ros2 topic echo /diagnostics`` shows the same.
"""

from __future__ import annotations

import math

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

#: diagnostic_msgs/DiagnosticStatus levels (as bytes in the message).
OK, WARN, ERROR = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR


class CycleTimeHistogram:
    """Percentiles of a run's cycle times in fixed memory: ``bin_ms``-wide bins up to
    ``max_ms`` (longer cycles count in the last bin).  A percentile is the upper edge
    of its bin, so it is exact to ``bin_ms``."""

    def __init__(self, bin_ms: float = 0.01, max_ms: float = 100.0) -> None:
        if bin_ms <= 0 or max_ms <= bin_ms:
            raise ValueError("need 0 < bin_ms < max_ms")
        self.bin_ms = bin_ms
        self.counts = np.zeros(int(math.ceil(max_ms / bin_ms)), dtype=np.int64)
        self.total = 0

    def add(self, ms: float) -> None:
        """Count one cycle of ``ms`` milliseconds (NaN is ignored)."""
        if not ms >= 0.0:  # NaN or negative
            return
        self.counts[min(int(ms / self.bin_ms), self.counts.size - 1)] += 1
        self.total += 1

    def percentile(self, q: float) -> float | None:
        """The ``q``-th percentile (0..100), ms; None before the first cycle."""
        if self.total == 0:
            return None
        rank = max(1, int(math.ceil(q / 100.0 * self.total)))
        index = int(np.searchsorted(np.cumsum(self.counts), rank))
        return round((index + 1) * self.bin_ms, 6)


class StampWindow:
    """First and last sim-time stamp of a node's outputs, s (rates: ``summary.observed_rate``)."""

    def __init__(self) -> None:
        self.first: float | None = None
        self.last: float | None = None

    def add(self, stamp: float) -> None:
        if self.first is None:
            self.first = stamp
        self.last = stamp

    def items(self) -> dict:
        return {} if self.first is None else {"first_stamp": self.first, "last_stamp": self.last}


class CounterWatch:
    """The level of a node's status from its counters: WARN while a fault counter grows.

    ``check(values)`` compares with the values of the previous report: WARN if a counter of
    ``faults`` grew by more than ``share`` of the ticks that passed (``ticks_key``; without
    it, by more than 0), naming the counters and by how much; else OK.  Only the growth
    counts, so a fault in the past does not keep the node at WARN.
    """

    def __init__(self, faults: tuple[str, ...], ticks_key: str | None = None, share: float = 0.0) -> None:
        self.faults, self.ticks_key, self.share = faults, ticks_key, share
        self._last: dict = {}

    def check(self, values: dict) -> tuple[bytes, str]:
        last, self._last = self._last, dict(values)
        ticks = (int(values.get(self.ticks_key, 0) or 0) - int(last.get(self.ticks_key, 0) or 0)
                 if self.ticks_key else 0)
        grown = []
        for key in self.faults:
            delta = int(values.get(key, 0) or 0) - int(last.get(key, 0) or 0)
            if delta > self.share * max(ticks, 0):
                grown.append(f"{key} +{delta}" + (f" in {ticks} ticks" if self.ticks_key else ""))
        return (WARN, "; ".join(grown)) if grown else (OK, "ok")


def diagnostic_array(name: str, message: str, values: dict, level: bytes = OK) -> DiagnosticArray:
    """One status ``name`` with ``values`` as key/value strings (floats with repr: exact)."""
    status = DiagnosticStatus(level=level, name=name, message=message)
    status.values = [KeyValue(key=str(k), value=repr(v) if isinstance(v, float) else str(v))
                     for k, v in values.items()]
    return DiagnosticArray(status=[status])


def parse_value(text: str):
    """A key/value string back to int, float or the text itself."""
    try:
        value = float(text)
    except ValueError:
        return text
    return int(value) if value.is_integer() and "." not in text and "e" not in text.lower() else value
