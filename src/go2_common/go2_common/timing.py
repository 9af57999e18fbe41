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
        #: A node that acts on some ticks only (the policy: 1 in 10) sleeps until shortly
        #: before the next of them instead of being woken by every LowState
        #: (``TickSleeper``); lockstep has no wall-clock relation to sleep by.
        self.sleeps_between_ticks = not lockstep

    def __repr__(self) -> str:
        return f"TimingPolicy({self.mode!r})"


class TickSleeper:
    """How long a realtime node that acts every ``period_ticks`` ticks may sleep.

    Each wake-up by a message costs ~0.1 ms of CPU on the development VM (the kernel's
    and the DDS threads' part, docs/performance.md); a policy woken by every 500 Hz
    LowState spends 9 of 10 of them on ticks it does not use.  This estimates the
    wall time per tick from the ticks the node acted on (``acted``: their stamps
    and arrival times) and, from the newest tick seen (``seen``), gives the time
    until ``margin_ticks`` before the next tick it acts on (``sleep_s``).  The queue
    must hold the messages that arrive meanwhile (one period's worth).

    Args:
        period_ticks: the node acts on ticks ``k % period_ticks == 0``.
        margin_ticks: wake up this many ticks before that tick is due.
        max_sleep_s: longest single sleep (the node still serves its other work).
    """

    def __init__(self, period_ticks: int, margin_ticks: float = 1.5, max_sleep_s: float = 0.02) -> None:
        if period_ticks < 1 or margin_ticks < 0 or max_sleep_s <= 0:
            raise ValueError("need period_ticks >= 1, margin_ticks >= 0, max_sleep_s > 0")
        self.period_ticks, self.margin_ticks, self.max_sleep_s = period_ticks, margin_ticks, max_sleep_s
        self.wall_per_tick_s: float | None = None
        self._acted: tuple[int, float] | None = None
        self._seen: tuple[int, float] | None = None

    def reset(self) -> None:
        self.wall_per_tick_s, self._acted, self._seen = None, None, None

    def seen(self, tick: int, wall_s: float) -> None:
        """A message of ``tick`` was taken at ``wall_s`` (monotonic)."""
        if self._seen is None or tick >= self._seen[0]:
            self._seen = (tick, wall_s)

    def acted(self, tick: int, wall_s: float) -> None:
        """The node acted on ``tick`` at ``wall_s``: one more sample of the wall time per tick
        (only from consecutive action ticks, so that a stall or a resync does not count)."""
        if self._acted is not None and 0 < tick - self._acted[0] <= self.period_ticks:
            sample = (wall_s - self._acted[1]) / (tick - self._acted[0])
            if sample > 0:
                self.wall_per_tick_s = (sample if self.wall_per_tick_s is None
                                        else 0.8 * self.wall_per_tick_s + 0.2 * sample)
        self._acted = (tick, wall_s)
        self.seen(tick, wall_s)

    def sleep_s(self, now_s: float) -> float:
        """Seconds to sleep from ``now_s`` (0: stay awake; also before the first estimate)."""
        if self.wall_per_tick_s is None or self._seen is None:
            return 0.0
        tick, at = self._seen
        next_tick = (tick // self.period_ticks + 1) * self.period_ticks
        wake_at = at + (next_tick - tick - self.margin_ticks) * self.wall_per_tick_s
        return max(0.0, min(wake_at - now_s, self.max_sleep_s))
