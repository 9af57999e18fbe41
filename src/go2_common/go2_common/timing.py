"""The stack's timing rules that every node shares (ROS-free).

Time is owned by the bridge: a tick ``k`` is the 2 ms control step whose LowState
carries ``tick = k`` and ``stamp = k * CONTROL_DT`` (sim time).  Every node keys its
work on ticks, never on its own clock.

* ``lockstep``: the bridge steps tick ``k + 1`` only once the LowCmd of tick ``k``
  has come; each node waits for the inputs due at a tick (they always come), and
  runs are deterministic.
* ``realtime``: the bridge steps on the wall clock (``realtime_factor``); a node
  takes the newest inputs there are, skips a backlog, and an answer after the
  tick's deadline counts as late.

A restart is a tick far behind the newest one seen: the simulation started over
from tick 0 (a bridge restarted under a running stack), and a node then resets
its state (``is_restart``).
"""

from __future__ import annotations

from typing import Literal

TimingMode = Literal["lockstep", "realtime"]
MODES: tuple[str, ...] = ("lockstep", "realtime")
#: A tick this many ticks (2 s) or more behind the newest one seen means a restart.
RESTART_TICK_GAP = 1000


def is_restart(tick: int, newest_tick: int) -> bool:
    """Whether ``tick`` comes from a restarted simulation (see the module docstring)."""
    return tick < newest_tick - RESTART_TICK_GAP
