"""A small stand-in for ROS 2's ``diagnostic_aggregator`` (the PyPI ROS wheels lack it).

Like the original's default analyzer (ros/diagnostics, ``aggregator_node``) it reads every
``DiagnosticStatus`` on ``/diagnostics``, keeps the newest of each status name, and once
per second (``publish_period_s``) publishes them all on ``/diagnostics_agg``
(diagnostic_msgs/DiagnosticArray), each name under the prefix ``/<path>/`` (parameter
``path``, default ``go2``), plus one summary status ``/<path>`` whose level is the worst
of them. A status that has not been updated for ``stale_after_s`` (default 5 s, the
original's timeout) is reported at level STALE, with its last values and message kept:
a node that died or hangs shows as STALE, not as the OK it last said.

What it leaves out: the original's analyzer plugins and their YAML (grouping by name
patterns, ``expected`` names, ``discard_stale``), and ``/diagnostics_toplevel_state``.
The bookkeeping (``Aggregator``) is ROS-free and unit-tested.
"""

from __future__ import annotations

import dataclasses
import math

#: diagnostic_msgs/DiagnosticStatus levels (OK 0, WARN 1, ERROR 2, STALE 3), as ints.
OK, WARN, ERROR, STALE = 0, 1, 2, 3
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR", STALE: "STALE"}


@dataclasses.dataclass
class AggregatorConfig:
    """Settings of the aggregator (its ROS parameters)."""

    #: A status not updated for this long is STALE, s (wall clock).
    stale_after_s: float = 5.0
    #: Period of /diagnostics_agg, s.
    publish_period_s: float = 1.0
    #: Prefix of the aggregated names: ``/<path>/<status name>``, and the summary ``/<path>``.
    path: str = "go2"

    def __post_init__(self) -> None:
        for name in ("stale_after_s", "publish_period_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not self.path.strip("/") or any(c.isspace() for c in self.path):
            raise ValueError(f"path must be a non-empty name without spaces, got {self.path!r}")


@dataclasses.dataclass
class Item:
    """One aggregated status: what the node last said, and when (wall clock, s)."""

    name: str
    level: int
    message: str
    hardware_id: str
    values: list[tuple[str, str]]
    received_at: float


class Aggregator:
    """The newest status of each name, and the report with STALE for the old ones."""

    def __init__(self, config: AggregatorConfig | None = None) -> None:
        self.config = config or AggregatorConfig()
        self.items: dict[str, Item] = {}

    def update(self, name: str, level: int, message: str, values, now: float, hardware_id: str = "") -> None:
        """Take one received status (``values``: (key, value) pairs) at wall time ``now``, s."""
        level = int(level)
        if level not in LEVEL_NAMES:  # an unknown level is no reason to drop the status
            message = f"{message} (unknown level {level})"
            level = ERROR
        self.items[name] = Item(name, level, message, hardware_id, [(str(k), str(v)) for k, v in values], now)

    def report(self, now: float) -> list[Item]:
        """The summary first, then every status by name, the old ones at STALE."""
        prefix = "/" + self.config.path.strip("/")
        out = []
        for name in sorted(self.items):
            item = self.items[name]
            age = now - item.received_at
            if age > self.config.stale_after_s:
                out.append(dataclasses.replace(item, name=f"{prefix}/{name}", level=STALE,
                                               message=f"no update for {age:.1f} s (last: "
                                                       f"{LEVEL_NAMES[item.level]}, {item.message})"))
            else:
                out.append(dataclasses.replace(item, name=f"{prefix}/{name}"))
        worst = max((item.level for item in out), default=STALE)
        if out:
            bad = [f"{item.name.rsplit('/', 1)[-1]} {LEVEL_NAMES[item.level]}" for item in out if item.level != OK]
            message = "; ".join(bad) if bad else "all OK"
        else:
            message = "no diagnostics received"
        summary = Item(prefix, worst, message, "", [("statuses", str(len(out)))], now)
        return [summary, *out]


def main(args=None) -> None:
    from go2_tools._diagnostic_aggregator_node import main as run  # noqa: PLC0415 (rclpy)

    run(args)


if __name__ == "__main__":
    main()
