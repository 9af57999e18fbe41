"""Several of the stack's nodes in one process, one thread each (``bringup.py --compose``).

What it stands in for: an rclcpp component container (``rclcpp_components``), which
has no rclpy counterpart.  Each node is the same class that runs alone as its own
executable (``NODE_CLASSES``), built with its own ``--ros-args`` (parameter files,
``-p`` overrides, namespace, remaps: ``Node(cli_args=...)``), and runs its own
``run(executor)`` loop in a thread of its own.  Topics, parameters, services and
diagnostics are the same as with separate processes.

Why: on the 2-core development VM a message between processes costs its reader
160-230 us of CPU (a wake-up of another process and Fast DDS's receive threads),
one between two nodes of a process ~60 us (docs/performance.md).  The bridge ->
estimator/LLC -> bridge chain runs one node after the other anyway, so the two can
share a process (and the GIL) without losing parallelism.

The container is started by bringup with one JSON argument, a list of::

    {"name": "bridge", "package": "sim_bridge_node", "ros_args": ["--ros-args", ...],
     "rt_priority": 80 | null, "cpus": [0] | null}

Scheduling is per thread: each node's thread takes its SCHED_FIFO priority and CPUs
once every node is built (loading runs at normal priority, as for a node process), and
the process's other threads (Fast DDS's) take the highest priority and the union of the
CPUs.  Each node thread is named ``go2:<name>`` (``/proc/<pid>/task/*/comm``), so that
bringup can tell the nodes' CPU apart (``ProcessGroup.cpu_seconds``).

Stop: SIGINT / SIGTERM ask every node to stop (``TickNode.request_stop``); each then
reports and is destroyed as a node process would be.  A node whose loop ends by itself
(the bridge after ``duration_s``) stops the others too; the exit code is the first
nonzero ``SystemExit`` code of a node, 1 for a node that raised, else 0.
"""

from __future__ import annotations

import ctypes
import importlib
import json
import os
import sys
import threading
import traceback

#: The node class of each package, as its executable's ``main`` builds it.
NODE_CLASSES = {
    "sim_bridge_node": "sim_bridge_node.node:SimBridgeNode",
    "state_estimator_node": "state_estimator_node.node:StateEstimatorNode",
    "ccmpc_node": "ccmpc_node.node:CcmpcNode",
    "policy_node": "policy_node.node:PolicyNode",
}
#: Prefix of a node thread's name (``comm``, at most 15 bytes in all).
THREAD_NAME_PREFIX = "go2:"
#: The GIL's switch interval, s (Python's default 5 ms is 2.5 ticks: a woken node thread
#: could wait that long behind one that computes).
SWITCH_INTERVAL_S = 0.0005


class ContainerError(ValueError):
    """A malformed container specification."""


def parse_spec(text: str) -> list[dict]:
    """The node entries of the JSON ``text`` (see the module docstring), checked."""
    try:
        entries = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ContainerError(f"the container's specification is not JSON: {exc}") from None
    if not isinstance(entries, list) or not entries:
        raise ContainerError("the container's specification must be a non-empty list of nodes")
    names = set()
    for entry in entries:
        if not isinstance(entry, dict) or not {"name", "package", "ros_args"} <= set(entry):
            raise ContainerError(f"a node entry needs name, package and ros_args: {entry!r}")
        if entry["package"] not in NODE_CLASSES:
            raise ContainerError(f"{entry['name']}: package {entry['package']!r} cannot be composed "
                                 f"(composable: {', '.join(NODE_CLASSES)})")
        if entry["name"] in names:
            raise ContainerError(f"node {entry['name']!r} is listed twice")
        names.add(entry["name"])
        if len((THREAD_NAME_PREFIX + entry["name"]).encode()) > 15:
            raise ContainerError(f"node name {entry['name']!r} is too long for a thread name")
    return entries


def node_class(package: str):
    module_name, class_name = NODE_CLASSES[package].split(":")
    return getattr(importlib.import_module(module_name), class_name)


def _name_this_thread(name: str) -> None:
    """Set the calling thread's kernel name (Linux ``prctl(PR_SET_NAME)``; elsewhere a no-op)."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(15, ctypes.c_char_p(name.encode()[:15]), 0, 0, 0)  # PR_SET_NAME = 15
    except (OSError, AttributeError):
        pass


def _schedule_this_thread(entry: dict, logger) -> None:
    """The entry's SCHED_FIFO priority and CPUs for the calling thread; warnings, never raises."""
    cpus, priority = entry.get("cpus"), entry.get("rt_priority")
    if cpus:
        try:
            os.sched_setaffinity(0, set(cpus))
            logger.info(f"thread pinned to CPU(s) {sorted(cpus)}")
        except (OSError, AttributeError) as exc:
            logger.warn(f"cannot pin the thread to CPU(s) {sorted(cpus)} ({exc}); not pinned")
    if priority is not None:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(int(priority)))
            logger.info(f"thread at SCHED_FIFO priority {priority}")
        except (OSError, AttributeError) as exc:
            logger.warn(f"cannot set SCHED_FIFO {priority} ({exc}); the thread runs at normal priority")


def _schedule_other_threads(entries: list[dict], own: set[int]) -> None:
    """Threads of this process that are no node's (Fast DDS's, the main one): the highest
    priority and the union of the CPUs of the nodes (they deliver every node's messages)."""
    from go2_common.realtime import for_each_thread  # noqa: PLC0415

    priorities = [e["rt_priority"] for e in entries if e.get("rt_priority") is not None]
    cpus = set().union(*(set(e["cpus"]) for e in entries if e.get("cpus")))

    def schedule(tid: int) -> None:
        if tid in own:
            return
        try:
            if cpus:
                os.sched_setaffinity(tid, cpus)
            if priorities:
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(max(priorities)))
        except ProcessLookupError:
            raise  # a thread that ended meanwhile: for_each_thread skips it
        except (OSError, AttributeError) as exc:
            print(f"[container] thread {tid}: scheduling not applied ({exc})", flush=True)

    for_each_thread(os.getpid(), schedule)


class _NodeThread(threading.Thread):
    def __init__(self, entry: dict, node, start_gate: threading.Event, stopped: threading.Event) -> None:
        super().__init__(name=THREAD_NAME_PREFIX + entry["name"], daemon=True)
        self.entry, self.node = entry, node
        self._gate, self._stopped = start_gate, stopped
        self.native_ready = threading.Event()
        self.exit_code = 0

    def run(self) -> None:
        from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: PLC0415

        _name_this_thread(self.name)
        self.native_ready.set()
        self._gate.wait()
        try:
            _schedule_this_thread(self.entry, self.node.get_logger())
            executor = SingleThreadedExecutor(context=self.node.context)
            executor.add_node(self.node)
            self.node.run(executor)
        except ExternalShutdownException:
            pass
        except SystemExit as exc:
            self.exit_code = exc.code if isinstance(exc.code, int) else 1
        except Exception:  # noqa: BLE001 - reported, and the container stops with 1
            traceback.print_exc()
            self.exit_code = 1
        finally:
            self._stopped.set()


def run_container(entries: list[dict]) -> int:
    """Build the nodes, run them until one ends or a stop signal; return the exit code."""
    from go2_common.ros_support import (  # noqa: PLC0415
        _ignore_stop_signals, _init_with_interrupt_signals, _stopped_while_loading, finish_tick_node)

    import rclpy  # noqa: PLC0415

    sys.setswitchinterval(SWITCH_INTERVAL_S)
    _init_with_interrupt_signals(None)
    threads: list[_NodeThread] = []
    stopped, gate = threading.Event(), threading.Event()
    code = 0
    try:
        for entry in entries:
            node = node_class(entry["package"])(cli_args=list(entry["ros_args"]), use_global_arguments=False)
            threads.append(_NodeThread(entry, node, gate, stopped))
        from go2_common.realtime import freeze_garbage_collector  # noqa: PLC0415

        freeze_garbage_collector()  # every node is built: no full collection in their loops
        for thread in threads:
            thread.start()
            thread.native_ready.wait()
        _schedule_other_threads(entries, {t.native_id for t in threads})
        gate.set()
        while not stopped.wait(0.2):
            pass
    except KeyboardInterrupt:
        pass
    except RuntimeError as exc:
        if not _stopped_while_loading(exc):
            raise
    finally:
        _ignore_stop_signals()
        gate.set()
        for thread in threads:
            thread.node.request_stop()
        for thread in threads:
            if thread.ident is None:
                continue  # stopped while the nodes were being built: it never started
            thread.join(timeout=10.0)
            if thread.is_alive():
                print(f"[container] {thread.name} did not stop within 10 s", flush=True)
        for thread in threads:
            code = code or thread.exit_code
            finish_tick_node(thread.node)
        if rclpy.ok():
            rclpy.shutdown()
    return code


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: node_container '<JSON list of nodes>' (bringup.py --compose starts it)", file=sys.stderr)
        raise SystemExit(2)
    try:
        entries = parse_spec(argv[0])
    except ContainerError as exc:
        print(f"node_container: {exc}", file=sys.stderr)
        raise SystemExit(2) from None
    raise SystemExit(run_container(entries))


if __name__ == "__main__":
    main()
