"""Shared pieces of the verbs: errors, the short-lived CLI node, graph discovery waits."""

from __future__ import annotations

import os
import sys
import time
from contextlib import contextmanager
from typing import Callable, Iterator

from ..dds_teardown import TEARDOWN_TIMEOUT_S, finish_within

#: Default upper bound for waiting on DDS discovery.  There is no ros2 daemon holding
#: the graph, so every command discovers it afresh; waits return early once the graph
#: is stable.  Measured here (Fast DDS, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST): a new
#: participant usually finds the others within 50 ms, but in ~40 % of the runs only at
#: the others' next periodic announcement, i.e. after up to 3 s (Fast DDS's default
#: announcement period), hence 4 s.
DEFAULT_SPIN_TIME = 4.0

_TEARDOWN = {"hung": False}  # see teardown_hung()


class CliError(Exception):
    """A user-facing error: printed without a traceback, exit status ``code``."""

    def __init__(self, message: str, code: int = 1) -> None:
        super().__init__(message)
        self.code = code


def absolute_topic(name: str) -> str:
    name = name.strip()
    return name if name.startswith("/") else "/" + name


def add_graph_arguments(parser) -> None:
    """``--spin-time`` / ``--no-daemon`` as ros2cli has them (there is no daemon here)."""
    parser.add_argument("--spin-time", type=float, default=DEFAULT_SPIN_TIME, metavar="SEC",
                        help="Upper bound in seconds for waiting on DDS discovery "
                             f"(default {DEFAULT_SPIN_TIME}; returns early once the graph is "
                             "stable)")
    parser.add_argument("--no-daemon", action="store_true",
                        help="Accepted for compatibility; there is no ros2 daemon here")


def add_sim_time_argument(parser) -> None:
    parser.add_argument("--use-sim-time", action="store_true",
                        help="Enable ROS simulation time (the node clock follows /clock)")


@contextmanager
def ros_node(kind: str = "ros2cli", *, use_sim_time: bool = False,
             node_name: str | None = None) -> Iterator[object]:
    """rclpy initialised without its signal handlers, plus one hidden node.

    Ctrl-C stays a plain ``KeyboardInterrupt`` (rclpy's handler would shut the
    context down under the command's feet).
    """
    import rclpy
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    # args=[]: the command line belongs to this tool; rcl must not read "a:=b" in it as
    # (deprecated-syntax) global remap rules.
    rclpy.init(args=[], signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if use_sim_time else []
        node = rclpy.create_node(node_name or f"_{kind}_{os.getpid()}",
                                 enable_rosout=False, start_parameter_services=False,
                                 parameter_overrides=overrides)
        yield node
    finally:
        def teardown() -> None:
            try:
                if node is not None:
                    node.destroy_node()
            except Exception:  # noqa: BLE001 - nothing to do about it at exit
                pass
            finally:
                rclpy.try_shutdown()

        if not finish_within(teardown):
            _TEARDOWN["hung"] = True
            print(f"ros2: the DDS shutdown did not finish within {TEARDOWN_TIMEOUT_S:g} s (a Fast DDS "
                  "deadlock, see go2_tools/dds_teardown.py); exiting without it", file=sys.stderr, flush=True)


def teardown_hung() -> bool:
    """Whether a ``ros_node`` teardown was given up on: the process must then leave with
    ``os._exit`` (a normal exit would wait in DDS's own destructors again)."""
    return _TEARDOWN["hung"]


def spin_until(node, predicate: Callable[[], bool], timeout: float | None,
               step: float = 0.05) -> bool:
    """Spin ``node`` until ``predicate()`` is true (True) or ``timeout`` s pass (False)."""
    import rclpy

    deadline = None if timeout is None else time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if deadline is not None and time.monotonic() >= deadline:
            return False
        rclpy.spin_once(node, timeout_sec=step if deadline is None
                        else max(0.0, min(step, deadline - time.monotonic())))


def _others(node) -> list[tuple[str, str]]:
    """Discovered nodes other than this one and other hidden (``_``-named) tool nodes."""
    own = (node.get_name(), node.get_namespace())
    return [n for n in node.get_node_names_and_namespaces()
            if n != own and not n[0].startswith("_")]


def wait_for_graph(node, spin_time: float, snapshot: Callable[[], object] | None = None,
                   settle: float = 0.7) -> None:
    """Spin until a (non-hidden) node has been discovered and ``snapshot()`` stopped changing
    for ``settle`` s (over two of the 0.3 s discovery announcements of config/fastdds_profile.xml).

    Gives up after ``spin_time`` s (then whatever was discovered is used).
    """
    import rclpy

    snapshot = snapshot or (lambda: (sorted(node.get_topic_names_and_types()),
                                     sorted(_others(node))))
    start = time.monotonic()
    last, last_change = None, start
    while True:
        rclpy.spin_once(node, timeout_sec=0.05)
        now = time.monotonic()
        current = snapshot()
        if current != last:
            last, last_change = current, now
        if _others(node) and now - last_change >= settle:
            return
        if now - start >= spin_time:
            return


def wait_for_topic(node, topic: str, spin_time: float) -> list[str]:
    """Types of ``topic`` once it has been discovered (``[]`` after ``spin_time``)."""
    found: list[str] = []

    def check() -> bool:
        for name, types in node.get_topic_names_and_types():
            if name == topic:
                found[:] = types
                return True
        return False

    spin_until(node, check, spin_time)
    return found


def print_flush(*args, **kwargs) -> None:
    print(*args, **kwargs, flush=True)
