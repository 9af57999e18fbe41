"""A Node base class whose 500 Hz subscriptions are served by a lean wait loop.

Why: rclpy's executor spends ~200 us of Python per ``spin_once`` (it rebuilds
its wait set and task machinery each time); at 500 Hz, with several hops per
tick, that alone would make the stack slower than real time on this 2-core
machine.  Waiting on an rcl wait set that holds just the tick subscriptions
costs ~5 us.  So a ``TickNode`` keeps its *tick subscriptions* (created with
``create_tick_subscription``) out of the executor and serves them in
``spin_ticks``; everything else (services, parameters, /cmd_vel, timers) stays
with a normal executor that the node's loop spins now and then
(``spin_others``).  Callbacks look the same either way: message in, handler
called.

The lean path uses rclpy's wait-set binding (``rclpy.impl.implementation_singleton``,
present in Jazzy); if it is missing, tick subscriptions fall back to the
executor transparently (slower, same behaviour).
"""

from __future__ import annotations

import collections
import contextlib
import time
from typing import Any, Callable

from rclpy.executors import Executor, ShutdownException, TimeoutException
from rclpy.node import Node

from go2_common.names import DIAGNOSTICS

try:  # rclpy's C binding of rcl wait sets (Jazzy); optional, see module docstring
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    _HAVE_WAITSET = hasattr(_rclpy, "WaitSet")
except ImportError:  # pragma: no cover - depends on the rclpy build
    _rclpy = None
    _HAVE_WAITSET = False


class _TickSubscription:
    __slots__ = ("subscription", "msg_type", "raw", "handler", "wakes")

    def __init__(self, subscription, msg_type, raw: bool, handler: Callable[[Any], None],
                 wakes: bool) -> None:
        self.subscription, self.msg_type, self.raw, self.handler = subscription, msg_type, raw, handler
        self.wakes = wakes


class TickNode(Node):
    """Node with lean-waited tick subscriptions (see the module docstring)."""

    def __init__(self, node_name: str, **kwargs) -> None:
        super().__init__(node_name, **kwargs)
        self._tick_subs: list[_TickSubscription] = []
        self._tick_sub_ids: set[int] = set()
        self._waitset = None
        self._waking: list[_TickSubscription] = []
        self._passive: list[_TickSubscription] = []
        self.lean_wait = _HAVE_WAITSET
        self._last_other_spin = 0.0
        #: Messages that could not be decoded, per topic (create_decoded_subscription).
        self.undecodable: collections.Counter = collections.Counter()
        self._diagnostics = None  # (publisher, status name, values callable) once enabled
        self._last_diagnostics = 0.0
        self._stop_requested = False

    def running(self) -> bool:
        """Whether the node's loop goes on: its context is up and no stop was requested
        (``request_stop``: a node container stopping the nodes of its threads, whose loops
        a KeyboardInterrupt of the main thread does not reach)."""
        return not self._stop_requested and self.context.ok()

    def request_stop(self) -> None:
        """Make ``running`` false: the loop returns at its next wake-up (<= its wait timeout)."""
        self._stop_requested = True

    def report_diagnostics(self, name: str, values: Callable[[], dict],
                           level: Callable[[dict], tuple[bytes, str]] | None = None) -> None:
        """Publish ``values()`` on /diagnostics as status ``name`` once per wall second (from
        ``spin_others``) and once more when the node stops (``publish_diagnostics``), with
        the level and message ``level(values)`` gives (default OK); see
        ``go2_common.diagnostics``."""
        from diagnostic_msgs.msg import DiagnosticArray  # noqa: PLC0415

        self._diagnostics = (self.create_publisher(DiagnosticArray, DIAGNOSTICS, 10), name, values, level)

    def publish_diagnostics(self) -> None:
        """Publish the diagnostics now (no-op unless ``report_diagnostics`` was called)."""
        if self._diagnostics is None:
            return
        from go2_common.diagnostics import OK, diagnostic_array  # noqa: PLC0415

        publisher, name, values, level = self._diagnostics
        self._last_diagnostics = time.monotonic()
        current = values()
        status, message = level(current) if level is not None else (OK, "ok")
        publisher.publish(diagnostic_array(name, message, current, status))

    def create_tick_subscription(self, msg_type, topic: str, handler: Callable[[Any], None], qos,
                                 raw: bool = False, wakes: bool = True):
        """Subscribe ``topic``; ``handler`` gets the message (bytes when ``raw``) in ``spin_ticks``.

        ``wakes=False``: a *passive* subscription -- not in the wait set, its queue is
        drained (before the waking ones' messages are handled) whenever ``spin_ticks``
        returns from its wait.  For a topic whose messages come before the one that
        triggers the work (the MPC's /lowstate before /state_estimate of the same
        tick): one wake-up per tick instead of two, each ~0.1 ms of Python.  Its
        queue must hold what arrives between two wake-ups."""
        sub = self.create_subscription(msg_type, topic, handler, qos, raw=raw)
        self._tick_subs.append(_TickSubscription(sub, msg_type, raw, handler, wakes))
        self._tick_sub_ids.add(id(sub))
        self._waitset = None  # rebuilt with the new size on the next wait
        return sub

    def create_decoded_subscription(self, msg_type, topic: str, decode: Callable[[bytes], Any],
                                    handler: Callable[[Any], None], qos, wakes: bool = True):
        """A raw tick subscription whose bytes ``decode`` (e.g. ``fast_cdr.decode_lowstate``)
        turns into a record for ``handler``.  A message that does not decode (``ValueError``,
        which ``fast_cdr.CdrLayoutError`` is) is counted in ``undecodable`` and logged."""

        def on_raw(raw: bytes) -> None:
            try:
                record = decode(raw)
            except ValueError as exc:
                self.undecodable[topic] += 1
                self.get_logger().warn(f"undecodable {topic} ignored ({self.undecodable[topic]} so far): "
                                       f"{exc}", throttle_duration_sec=1.0)
                return
            handler(record)

        return self.create_tick_subscription(msg_type, topic, on_raw, qos, raw=True, wakes=wakes)

    @property
    def subscriptions(self):
        """Subscriptions the executor serves: all but the tick subscriptions (lean path)."""
        subs = super().subscriptions
        if not self.lean_wait:
            return subs
        return [s for s in subs if id(s) not in self._tick_sub_ids]

    def spin_ticks(self, timeout_s: float, executor: Executor | None = None) -> int:
        """Wait up to ``timeout_s`` for tick messages; call their handlers; return how many.

        Returns as soon as at least one message was handled.  Without the lean
        path this spins ``executor`` once instead.
        """
        if not self.lean_wait:
            if executor is None:
                raise ValueError("spin_ticks needs the executor when the lean wait path is missing")
            executor.spin_once(timeout_sec=timeout_s)
            return 1
        if self._waitset is None:  # (re)built after a subscription was added
            self._waking = [t for t in self._tick_subs if t.wakes]
            self._passive = [t for t in self._tick_subs if not t.wakes]
            if not self._waking:
                raise ValueError("spin_ticks needs at least one waking tick subscription")
            with self.context.handle:
                self._waitset = _rclpy.WaitSet(len(self._waking), 0, 0, 0, 0, 0, self.context.handle)
        waking, passive = self._waking, self._passive
        waitset = self._waitset
        with contextlib.ExitStack() as stack:
            waitset.clear_entities()
            for tick_sub in self._tick_subs:
                stack.enter_context(tick_sub.subscription.handle)
            for tick_sub in waking:
                waitset.add_subscription(tick_sub.subscription.handle)
            waitset.wait(max(0, int(timeout_s * 1e9)))
            ready = waitset.get_ready_entities("subscription")
            # Passive queues first: their messages come before the waking ones'.
            handled = sum(self._drain(t) for t in passive)
            for tick_sub in waking:
                if tick_sub.subscription.handle.pointer in ready:
                    handled += self._drain(tick_sub)
        return handled

    def drain_ticks(self) -> int:
        """Handle every queued message of every tick subscription, without waiting; return
        how many.  For a node that paces itself by the wall clock and reads its inputs when
        it acts (the realtime bridge): its subscriptions can then be passive, and it sleeps
        instead of being woken by each message (~0.1 ms of CPU per wake-up here).  Needs
        the lean path (``lean_wait``): without it the executor serves the subscriptions."""
        if not self.lean_wait:
            raise ValueError("drain_ticks needs rclpy's wait-set binding (see lean_wait)")
        with contextlib.ExitStack() as stack:
            for tick_sub in self._tick_subs:
                stack.enter_context(tick_sub.subscription.handle)
            return sum(self._drain(t) for t in self._tick_subs)

    @staticmethod
    def _drain(tick_sub: _TickSubscription) -> int:
        """Take and handle every queued message of ``tick_sub``; return how many."""
        handle, count = tick_sub.subscription.handle, 0
        while True:
            taken = handle.take_message(tick_sub.msg_type, tick_sub.raw)
            if taken is None:
                return count
            count += 1
            tick_sub.handler(taken[0])

    def spin_others(self, executor: Executor, period_s: float = 0.1, max_callbacks: int = 50,
                    budget_s: float = 0.01) -> None:
        """Serve services, parameters and non-tick subscriptions: every ready callback, at
        most every ``period_s``.

        A wait of the executor rebuilds its wait set from every entity of the node
        (services, parameter services, the QoS event handlers of each publisher and
        subscription): 1-2 ms of Python per call measured with cProfile in the bridge, even
        when nothing is ready.  At 50 Hz that was 8 % of a core per node; so it runs at most
        every ``period_s`` (10 Hz), and a service call or a /cmd_vel change takes effect up
        to ~0.1 s (wall) later.  Each time it serves all that is ready (up to
        ``max_callbacks`` or ``budget_s``), so that a backlog -- the latched
        /controller/status history, the QoS events of a recorder that joins -- does not
        wait one period per callback.  It also publishes the node's diagnostics once per
        wall second (``report_diagnostics``).
        """
        now = time.monotonic()
        if self._diagnostics is not None and now - self._last_diagnostics >= 1.0:
            self.publish_diagnostics()
        if now - self._last_other_spin < period_s:
            return
        self._last_other_spin = now
        deadline = now + budget_s
        for _ in range(max_callbacks):
            try:
                handler, _entity, _node = executor.wait_for_ready_callbacks(timeout_sec=0.0)
            except (TimeoutException, ShutdownException):
                return  # nothing (more) is ready
            handler()
            if handler.exception() is not None:
                raise handler.exception()
            if time.monotonic() > deadline:
                return
