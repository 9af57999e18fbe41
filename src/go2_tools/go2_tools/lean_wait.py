"""Serving a few subscriptions without rclpy's executor.

Why: one ``spin_once`` of rclpy's executor rebuilds its wait set from every entity of
the node and dispatches one callback, 0.2-0.5 ms of Python per message here.  A tool
that listens to a 500 Hz topic on a machine whose CPUs the control stack keeps busy
(``ros2 bag record``, ``ros2 topic hz``) then falls behind, its queue overflows and it
loses messages: ``topic hz`` on the stack's /lowcmd reported 220-250 Hz while the topic
ran at 406 Hz.  An rcl wait set that holds just the tool's subscriptions costs a few
microseconds per wait, and every queued message is taken at once.

Uses rclpy's wait-set binding (``rclpy.impl.implementation_singleton``, present in
Jazzy); ``AVAILABLE`` is False where it is missing, and callers then spin an executor.
"""

from __future__ import annotations

import contextlib
from typing import Any, Callable, Sequence

try:  # rclpy's C binding of rcl wait sets (Jazzy); optional, see the module docstring
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

    AVAILABLE = hasattr(_rclpy, "WaitSet")
except ImportError:  # pragma: no cover - depends on the rclpy build
    _rclpy = None
    AVAILABLE = False


class LeanWaiter:
    """Waits on an rcl wait set holding only the subscriptions passed to ``wait_and_take``.

    ``context``: the rclpy context of the subscriptions' node (``node.context``).  The
    wait set is rebuilt when the number of subscriptions changes.
    """

    def __init__(self, context) -> None:
        if not AVAILABLE:
            raise RuntimeError("rclpy has no wait-set binding here; spin an executor instead")
        self._context = context
        self._waitset = None
        self._size = -1

    def wait_and_take(self, subscriptions: Sequence, timeout_s: float,
                      handle: Callable[[Any, Any, dict], None], raw: bool = True) -> int:
        """Wait up to ``timeout_s`` until one of ``subscriptions`` has a message, then take
        every queued message of the ready ones, calling ``handle(subscription, message,
        info)`` for each (``message``: CDR bytes when ``raw``, else the message object;
        ``info``: rmw's message info, e.g. ``received_timestamp`` in ns).  Returns how
        many messages were taken (0 after a timeout, or without subscriptions)."""
        if not subscriptions:
            return 0
        if self._waitset is None or self._size != len(subscriptions):
            with self._context.handle:
                self._waitset = _rclpy.WaitSet(len(subscriptions), 0, 0, 0, 0, 0, self._context.handle)
            self._size = len(subscriptions)
        waitset = self._waitset
        taken_count = 0
        with contextlib.ExitStack() as stack:
            waitset.clear_entities()
            for sub in subscriptions:
                stack.enter_context(sub.handle)
                waitset.add_subscription(sub.handle)
            waitset.wait(max(0, int(timeout_s * 1e9)))
            ready = waitset.get_ready_entities("subscription")
            for sub in subscriptions:
                if sub.handle.pointer not in ready:
                    continue
                while True:
                    taken = sub.handle.take_message(sub.msg_type, raw)
                    if taken is None:
                        break
                    handle(sub, taken[0], taken[1])
                    taken_count += 1
        return taken_count
