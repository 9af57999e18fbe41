"""ROS-facing helpers shared by the nodes: QoS profiles and config <-> ROS parameters.

Like ``conversions``, this module needs rclpy; the algorithm modules never
import it.

Parameters: every field of a node's config dataclass is declared as a ROS
parameter with the dataclass default (nested dataclasses as dotted names, e.g.
``kalman.process_noise_velocity``), so ``--ros-args --params-file node.yaml``,
``-p name:=value`` and ``ros2 param`` all work, and the node builds its typed
config from the declared values (type errors are reported with the key).
"""

from __future__ import annotations

import gc
import os
import threading
import time
from pathlib import Path

from typing import TypeVar

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from go2_common.config import config_from_dict, flatten, unflatten

T = TypeVar("T")

#: Control topics (/lowstate, /lowcmd, /state_estimate, /ccmpc/output, /policy/action):
#: reliable, because lockstep mode must not lose a tick; a small queue, because only the
#: newest few ticks are ever of use.
CONTROL_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: Status / latched-ish topics (controller status, the last /cmd_vel): late joiners get the last one.
LATCHED_QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: A reader that must see every message of a latched topic, not only the newest one it
#: has not taken yet (/controller/status: every transition); a reader of LATCHED_QOS's
#: depth 1 keeps one.
STATUS_LOG_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                            history=HistoryPolicy.KEEP_LAST,
                            durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Subscriptions to user commands (/cmd_vel): reliable and VOLATILE, so both a latched
#: (transient-local) publisher and a plain one such as ``ros2 topic pub`` match (a
#: transient-local subscription would refuse volatile publishers).
COMMAND_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                         history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: The robot's side of the unitree_sdk2 interface (go2_common.unitree_interface): a reader
#: of rt/lowstate and rt/lowcmd that is best effort matches a writer of either kind (the
#: robot's and Unitree's simulator's writers are reliable, its rt/lowcmd reader best
#: effort); only the newest samples matter in realtime.
ROBOT_READER_QOS = QoSProfile(depth=20, reliability=ReliabilityPolicy.BEST_EFFORT,
                              history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.VOLATILE)
#: Evaluation streams (ground truth, odometry): as control, deeper so a recorder keeps up.
STREAM_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        history=HistoryPolicy.KEEP_LAST)


def declare_config(node: Node, default: T, live: tuple[str, ...] = (),
                   ranges: dict[str, tuple[float, float]] | None = None) -> T:
    """Declare every field of config ``default`` as a parameter of ``node``; return the config.

    The returned config holds the parameter values (defaults overridden by a
    params file or ``-p``).  Raises ``go2_common.config.ConfigError`` on a bad value.

    Each parameter gets a descriptor (``ros2 param describe``): read-only unless it is in
    ``live`` (the ones the node applies while it runs, ``accept_live_changes``), so that
    ``ros2 param set`` refuses the others instead of being ignored; a range for a
    ``ranges`` entry, ``(low, high)``, which ROS enforces on a set.
    """
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor  # noqa: PLC0415

    flat = flatten(default)
    for name, value in flat.items():
        if node.has_parameter(name):
            continue
        descriptor = ParameterDescriptor(read_only=name not in live)
        descriptor.additional_constraints = (
            "applied while the node runs" if name in live else
            "read at start-up: set it with -p NAME:=VALUE or a params file")
        bounds = (ranges or {}).get(name)
        if bounds is not None:
            low, high = bounds
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise TypeError(f"a range needs a number parameter; {name} is {value!r}")
            if isinstance(value, int):
                descriptor.integer_range = [IntegerRange(from_value=int(low), to_value=int(high), step=0)]
            else:
                descriptor.floating_point_range = [FloatingPointRange(from_value=float(low),
                                                                      to_value=float(high), step=0.0)]
            descriptor.additional_constraints += f"; range [{low:g}, {high:g}]"
        node.declare_parameter(name, value, descriptor)
    values = {name: node.get_parameter(name).value for name in flat}
    return config_from_dict(type(default), unflatten(values))


def accept_live_changes(node: Node, config, live: tuple[str, ...], apply) -> None:
    """Let ``ros2 param set`` change the parameters ``live`` of ``config`` (declared with
    ``declare_config``) while ``node`` runs; any other one is refused with the reason.

    A change is checked as the config dataclass checks it at start-up (its
    ``__post_init__``): the candidate config is built from the current values and the new
    ones, and ``apply(candidate)`` gets it only if that succeeds (a ``ValueError`` is the
    refusal's reason).  rclpy runs the callback from the node's executor (``spin_others``,
    10 Hz), between ticks."""
    from rcl_interfaces.msg import SetParametersResult  # noqa: PLC0415

    names = set(flatten(config))

    def on_set(params) -> SetParametersResult:
        changes = {p.name: p.value for p in params if p.name in names}
        if not changes:
            return SetParametersResult(successful=True)  # not this config's parameters
        frozen = sorted(set(changes) - set(live))
        if frozen:
            return SetParametersResult(successful=False, reason=(
                f"{', '.join(frozen)} cannot change while the node runs (restart it with "
                f"-p NAME:=VALUE); live parameters: {', '.join(live)}"))
        current = flatten(state["config"])
        current.update(changes)
        try:
            candidate = config_from_dict(type(state["config"]), unflatten(current))
        except (ValueError, TypeError) as exc:  # ConfigError is a ValueError
            return SetParametersResult(successful=False, reason=str(exc))
        apply(candidate)
        state["config"] = candidate
        node.get_logger().info("live parameter change: " + ", ".join(f"{k}={v}" for k, v in changes.items()))
        return SetParametersResult(successful=True)

    state = {"config": config}
    node.add_on_set_parameters_callback(on_set)


#: Set by a SIGINT / SIGTERM while a node is being built (``_init_with_interrupt_signals``).
_STOP_SIGNALLED = threading.Event()


def _stopped_while_loading(exc: BaseException) -> bool:
    """Whether ``exc``, raised while building a node, is the stop signal's KeyboardInterrupt
    in disguise: raised inside a pybind11 call of rclpy, it comes out as a RuntimeError
    ("Unable to convert call argument ...")."""
    return isinstance(exc, RuntimeError) and _STOP_SIGNALLED.is_set()


def _init_with_interrupt_signals(args) -> None:
    """``rclpy.init`` without rclpy's signal handler: SIGINT and SIGTERM raise
    KeyboardInterrupt in the main thread instead, so the node is stopped (and can report)
    while its context is still valid."""
    import signal  # noqa: PLC0415

    import rclpy  # noqa: PLC0415
    from rclpy.signals import SignalHandlerOptions  # noqa: PLC0415

    def _interrupt(signum, frame):
        _STOP_SIGNALLED.set()
        raise KeyboardInterrupt

    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)


def finish_tick_node(node) -> None:
    """A stopped node's final words, then its destruction: ``final_report()`` where it
    has one, else its ``stats``, in the log, and the last /diagnostics (the run monitor's
    final counts) while the context is still valid."""
    report = getattr(node, "final_report", None)
    stats = report() if report is not None else getattr(node, "stats", None)
    if stats is not None:
        node.get_logger().info(f"stopped: {stats}")
    final_report = getattr(node, "publish_diagnostics", None)
    if final_report is not None and node.context.ok():
        try:  # the final counts, for the run monitor; the shutdown goes on regardless
            final_report()
        except Exception as exc:  # noqa: BLE001
            print(f"final diagnostics not published: {exc}", flush=True)
    node.destroy_node()


def _stop_signals_call(callback) -> None:
    """From now on SIGINT and SIGTERM only call ``callback`` (which sets a flag the node's
    loop checks), instead of raising KeyboardInterrupt.  Why: a KeyboardInterrupt raised
    while a pybind11 call of rclpy converts its arguments comes out as a RuntimeError
    ("Unable to convert call argument"), which escaped as a traceback at a stop.  Until
    the node is built, the stop stays a KeyboardInterrupt (it must abort the loading)."""
    import signal  # noqa: PLC0415

    def _request(signum, frame):
        callback()

    signal.signal(signal.SIGINT, _request)
    signal.signal(signal.SIGTERM, _request)


def _ignore_stop_signals() -> None:
    """No second KeyboardInterrupt while the node shuts down."""
    import signal  # noqa: PLC0415

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def run_spinning_node(node_factory, args=None, setup_errors: tuple = ()) -> None:
    """``main()`` of an observer node that spins an executor (robot_state_publisher, the
    Foxglove bridge): as ``run_tick_node``, SIGINT and SIGTERM raise KeyboardInterrupt
    during the set-up (a stop, not a traceback) and then end the spin loop, instead of
    shutting rclpy down under the node.  An exception of ``setup_errors`` raised by ``node_factory`` is
    printed and exits 2; ``close()`` of the node, if it has one, runs before it is destroyed."""
    import rclpy  # noqa: PLC0415
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: PLC0415

    _init_with_interrupt_signals(args)
    node = None
    try:
        node = node_factory()
        stop = threading.Event()
        _stop_signals_call(stop.set)
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.1)
    except setup_errors as exc:
        print(f"{exc}", flush=True)
        raise SystemExit(2) from None
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        if not _stopped_while_loading(exc):
            raise
    finally:
        _ignore_stop_signals()
        if node is not None:
            close = getattr(node, "close", None)
            if close is not None:
                close()
            node.destroy_node()
        rclpy.try_shutdown()


def run_tick_node(node_factory, args=None) -> None:
    """``main()`` of a node with a ``run(executor)`` loop: init, run, clean shutdown.

    rclpy's own signal handler is replaced: SIGINT and SIGTERM raise
    KeyboardInterrupt while the node is being built, and once it is, ask its loop to
    stop (``TickNode.request_stop``), so the node can log its final statistics while its
    context is still valid; then it is destroyed and rclpy shut down.

    With ``GO2_PROFILE_DIR`` set, the loop runs under cProfile and the profile is
    written to ``$GO2_PROFILE_DIR/<node name>.prof`` at exit (``python -m pstats``).
    With ``GO2_RT_PRIORITY`` set, the process goes to SCHED_FIFO once the node is
    built (``go2_common.realtime``).  Before the loop, the objects of the loading are
    frozen out of the garbage collector (``realtime.freeze_garbage_collector``).
    """
    from go2_common import realtime  # noqa: PLC0415

    import rclpy  # noqa: PLC0415
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor  # noqa: PLC0415

    _init_with_interrupt_signals(args)
    node, profiler, collections_before = None, None, None
    try:
        node = node_factory()
        _stop_signals_call(node.request_stop)  # the loop ends at its next wake-up
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        logger = node.get_logger()
        frozen, collect_ms = realtime.freeze_garbage_collector()  # no full collection in the loop
        logger.debug(f"garbage collector: {frozen} objects frozen (that collection took {collect_ms:.0f} ms)")
        collections_before = [g["collections"] for g in gc.get_stats()]
        realtime.apply_affinity_from_env(logger.info, logger.warn)
        realtime.apply_from_env(logger.info, logger.warn)
        if os.environ.get("GO2_PROFILE_DIR"):
            import cProfile  # noqa: PLC0415

            # CPU time, not wall: waits and preemption by other processes do not count.
            profiler = cProfile.Profile(time.process_time)
            profiler.enable()
        node.run(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RuntimeError as exc:
        if not _stopped_while_loading(exc):
            raise
    finally:
        if profiler is not None:
            profiler.disable()
            out = Path(os.environ["GO2_PROFILE_DIR"])
            try:
                out.mkdir(parents=True, exist_ok=True)
                profiler.dump_stats(str(out / f"{node.get_name()}.prof"))
            except OSError as exc:  # the profile is optional; the shutdown goes on
                print(f"GO2_PROFILE_DIR: cannot write the profile: {exc}", flush=True)
        _ignore_stop_signals()
        if node is not None:
            if collections_before is not None:
                counts = [g["collections"] - c for g, c in zip(gc.get_stats(), collections_before)]
                node.get_logger().info(f"garbage collections in the loop by generation: {counts}")
            finish_tick_node(node)
        if rclpy.ok():
            rclpy.shutdown()
