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


class TimingPolicy:
    """What a timing mode means for a node: the one place the lockstep / realtime rules
    are spelled out (nodes ask these, they do not compare mode strings).

    Args:
        mode: "lockstep" or "realtime".
    """

    def __init__(self, mode: str) -> None:
        if mode not in MODES:
            raise ValueError(f"timing mode must be one of {', '.join(MODES)}, got {mode!r}")
        self.mode = mode
        lockstep = mode == "lockstep"
        #: A tick waits until the inputs due at it have come (the bridge waits for the
        #: tick's LowCmd, the LLC for the MPC output and action due, the policy for the
        #: MPC output due); a timeout only guards against a stalled stack.
        self.waits_for_inputs = lockstep
        #: Input subscriptions wake the node (lockstep: the input may be what a waiting
        #: tick needs); realtime takes them passively on the next LowState's wake-up.
        self.inputs_wake = lockstep
        #: Inputs are queued and handed over in tick order as their ticks are processed.
        self.feeds_due_inputs = lockstep
        #: Each input is answered as it arrives, in order.
        self.answers_on_arrival = lockstep
        #: Only the newest waiting tick is answered, once the queue is drained; older
        #: ones are skipped (a node that fell behind catches up instead of lagging on).
        self.newest_only = not lockstep
        #: Inputs that miss their tick and answers after the tick's deadline are counted.
        self.counts_late = not lockstep
        #: The estimator publishes the estimate before it computes the LowCmd, so that the
        #: MPC starts on it sooner (lockstep keeps the deterministic order).
        self.estimate_first = not lockstep
        #: Sim time is paced by the wall clock (the bridge's realtime_factor).
        self.paced_by_wall_clock = not lockstep

    def __repr__(self) -> str:
        return f"TimingPolicy({self.mode!r})"

