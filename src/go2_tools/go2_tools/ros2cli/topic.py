"""``ros2 topic``: list, info, type, find, echo, hz, pub (ros2cli's flags)."""

from __future__ import annotations

import math
import sys
import time
from collections import deque

from .. import interfaces
from ..msg_format import (FieldError, get_field, message_to_csv, message_to_yaml,
                          parse_yaml_values, set_message_fields, value_to_text)
from ._common import (CliError, absolute_topic, add_graph_arguments, add_sim_time_argument,
                      print_flush, ros_node, spin_until, wait_for_graph, wait_for_topic)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("topic", help="Various topic related sub-commands",
                                   description="Various topic related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True

    p = verbs.add_parser("list", help="Output a list of available topics")
    p.add_argument("-t", "--show-types", action="store_true",
                   help="Additionally show the topic type")
    p.add_argument("-c", "--count-topics", action="store_true",
                   help="Only display the number of topics discovered")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Consider hidden topics as well")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_list)

    p = verbs.add_parser("info", help="Print information about a topic")
    p.add_argument("topic_name", help="Name of the ROS topic to get info (e.g. '/chatter')")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="Prints detailed information like the node name, node namespace, "
                        "topic type, GUID and QoS Profile of the publishers and subscribers")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_info)

    p = verbs.add_parser("type", help="Print a topic's type")
    p.add_argument("topic_name")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_type)

    p = verbs.add_parser("find", help="Output a list of available topics of a given type")
    p.add_argument("topic_type", help="Name of the ROS topic type to filter for "
                                      "(e.g. 'std_msgs/msg/String')")
    p.add_argument("-c", "--count-topics", action="store_true")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_find)

    from ..qos import add_qos_arguments

    p = verbs.add_parser("echo", help="Output messages from a topic")
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("message_type", nargs="?",
                   help="Type of the ROS message (e.g. 'std_msgs/msg/String'); found by "
                        "discovery when omitted")
    add_qos_arguments(p, "subscribe")
    p.add_argument("--csv", action="store_true",
                   help="Output all recursive fields separated by commas (e.g. for plotting)")
    p.add_argument("--field", metavar="FIELD",
                   help="Echo a selected field of a message. Use '.' to select sub-fields "
                        "(and, an extension, a number to index an array: motor_state.0.q)")
    p.add_argument("-f", "--full-length", action="store_true",
                   help="Output all elements for arrays, bytes, and string with a length > "
                        "'--truncate-length', by default they are truncated after "
                        "'--truncate-length' elements with '...'")
    p.add_argument("-l", "--truncate-length", type=int, default=128,
                   help="The length to truncate arrays, bytes, and string to (default: 128)")
    p.add_argument("--no-arr", action="store_true", help="Don't print array fields of messages")
    p.add_argument("--no-str", action="store_true", help="Don't print string fields of messages")
    p.add_argument("--flow-style", action="store_true",
                   help="Print collections in the block style (not available with csv format)")
    p.add_argument("--filter", dest="filter_expr", metavar="EXPR",
                   help="Python expression to filter messages that are printed. Expression "
                        "can use 'm' in order to access the message; e.g. 'm.tick % 100 == 0'")
    p.add_argument("--once", action="store_true", help="Print the first message received and "
                                                        "then exit")
    p.add_argument("--raw", action="store_true",
                   help="Echo the raw binary representation (the CDR bytes)")
    p.add_argument("--timeout", type=float, metavar="SEC",
                   help="(go2_tools extension) Give up after SEC seconds without a message "
                        "(exit status 1)")
    add_sim_time_argument(p)
    add_graph_arguments(p)
    p.set_defaults(func=cmd_echo)

    p = verbs.add_parser("hz", help="Print the average publishing rate to screen")
    p.add_argument("topic_name", help="Name of the ROS topic to listen to (e.g. '/chatter')")
    p.add_argument("-w", "--window", type=int, default=10000,
                   help="window size, in # of messages, for calculating rate (default: 10000)")
    p.add_argument("--filter", dest="filter_expr", metavar="EXPR",
                   help="only measure messages matching the specified Python expression "
                        "(on 'm')")
    p.add_argument("--wall-time", action="store_true",
                   help="calculates rate using wall time, which can be helpful when clock is "
                        "not published during simulation")
    add_sim_time_argument(p)
    add_graph_arguments(p)
    p.set_defaults(func=cmd_hz)

    p = verbs.add_parser("pub", help="Publish a message to a topic")
    p.add_argument("topic_name", help="Name of the ROS topic to publish to (e.g. '/chatter')")
    p.add_argument("message_type", help="Type of the ROS message (e.g. 'std_msgs/String')")
    p.add_argument("values", nargs="?", default="{}",
                   help="Values to fill the message with in YAML format (e.g. 'data: Hello "
                        "World'), otherwise the message will be published with default values")
    p.add_argument("-r", "--rate", type=float, default=1.0, metavar="N",
                   help="Publishing rate in Hz (default: 1)")
    p.add_argument("-p", "--print", dest="print_nth", type=int, default=1, metavar="N",
                   help="Only print every N-th published message (default: 1; 0: never)")
    group = p.add_mutually_exclusive_group()
    group.add_argument("-1", "--once", action="store_true", help="Publish one message and exit")
    group.add_argument("-t", "--times", type=int, default=0, metavar="N",
                       help="Publish this number of times and then exit")
    p.add_argument("-w", "--wait-matching-subscriptions", type=int, default=None, metavar="N",
                   help="Wait until finding the specified number of matching subscriptions. "
                        "Defaults to 1 when using '-1'/'--once'/'--times', otherwise 0")
    p.add_argument("--max-wait-time-secs", type=float, default=None, metavar="SEC",
                   help="Maximum time to wait for matching subscriptions (default: forever)")
    p.add_argument("--keep-alive", type=float, default=0.1, metavar="N",
                   help="Keep publishing node alive for N seconds after the last message "
                        "(default: 0.1)")
    p.add_argument("-n", "--node-name", help="Name of the created publishing node")
    add_qos_arguments(p, "publish")
    add_sim_time_argument(p)
    p.set_defaults(func=cmd_pub)


# ----------------------------------------------------------------------------- list/info


def _visible(name: str, include_hidden: bool) -> bool:
    from ..bag_recorder import is_hidden

    return include_hidden or not is_hidden(name)


def cmd_list(args) -> int:
    with ros_node() as node:
        wait_for_graph(node, args.spin_time)
        topics = sorted((n, t) for n, t in node.get_topic_names_and_types()
                        if _visible(n, args.include_hidden_topics))
    if args.count_topics:
        print_flush(len(topics))
        return 0
    for name, types in topics:
        print(f"{name} [{', '.join(types)}]" if args.show_types else name)
    sys.stdout.flush()
    return 0


def _require_topic(node, topic: str, spin_time: float) -> list[str]:
    types = wait_for_topic(node, topic, spin_time)
    if not types:
        raise CliError(f"Unknown topic '{topic}'")
    return types


def cmd_type(args) -> int:
    topic = absolute_topic(args.topic_name)
    with ros_node() as node:
        types = _require_topic(node, topic, args.spin_time)
    for type_name in types:
        print_flush(type_name)
    return 0


def cmd_find(args) -> int:
    wanted = interfaces.normalize_type(args.topic_type)
    with ros_node() as node:
        wait_for_graph(node, args.spin_time)
        topics = sorted(n for n, types in node.get_topic_names_and_types() if wanted in types)
    if args.count_topics:
        print_flush(len(topics))
    else:
        for name in topics:
            print_flush(name)
    return 0


def _gid(endpoint) -> str:
    gid = getattr(endpoint, "endpoint_gid", None) or []
    return ".".join(f"{b:02x}" for b in gid)


def _endpoint_text(endpoint) -> str:
    from ..qos import describe

    kind = getattr(endpoint.endpoint_type, "name", str(endpoint.endpoint_type))
    type_hash = getattr(endpoint, "topic_type_hash", "")
    lines = [f"Node name: {endpoint.node_name}",
             f"Node namespace: {endpoint.node_namespace}",
             f"Topic type: {endpoint.topic_type}",
             f"Topic type hash: {type_hash}",
             f"Endpoint type: {kind}",
             f"GID: {_gid(endpoint)}",
             "QoS profile:",
             describe(endpoint.qos_profile)]
    return "\n".join(lines)


def cmd_info(args) -> int:
    topic = absolute_topic(args.topic_name)
    with ros_node() as node:
        types = _require_topic(node, topic, args.spin_time)
        # Endpoints of one participant can arrive a moment apart (more so on a loaded
        # machine): let the counts settle.
        wait_for_graph(node, min(args.spin_time, 1.5),
                       snapshot=lambda: (len(node.get_publishers_info_by_topic(topic)),
                                         len(node.get_subscriptions_info_by_topic(topic))),
                       settle=0.5)
        publishers = node.get_publishers_info_by_topic(topic)
        subscriptions = node.get_subscriptions_info_by_topic(topic)
    type_text = types[0] if len(types) == 1 else str(types)
    if not args.verbose:
        print_flush(f"Type: {type_text}\nPublisher count: {len(publishers)}\n"
                    f"Subscription count: {len(subscriptions)}")
        return 0
    out = [f"Type: {type_text}", "", f"Publisher count: {len(publishers)}", ""]
    for endpoint in publishers:
        out += [_endpoint_text(endpoint), ""]
    out += [f"Subscription count: {len(subscriptions)}", ""]
    for endpoint in subscriptions:
        out += [_endpoint_text(endpoint), ""]
    print_flush("\n".join(out).rstrip("\n"))
    return 0


# ----------------------------------------------------------------------------- echo


def _compile_filter(expr: str | None):
    if not expr:
        return None
    try:
        code = compile(expr, "<filter>", "eval")
    except SyntaxError as exc:
        raise CliError(f"invalid --filter expression: {exc}") from None

    def accept(msg) -> bool:
        try:
            return bool(eval(code, {"math": math}, {"m": msg}))  # noqa: S307 - user's own expression
        except Exception as exc:  # noqa: BLE001
            raise CliError(f"--filter expression failed on a message: {exc}") from None

    return accept


def _resolve_type(node, topic: str, given: str | None, spin_time: float) -> str:
    if given:
        return interfaces.normalize_type(given)
    types = wait_for_topic(node, topic, spin_time)
    if not types:
        raise CliError(f"Could not determine the type for the passed topic '{topic}' "
                       f"(not discovered within {spin_time:g} s); pass the type as the "
                       f"second argument to wait for it")
    if len(types) > 1:
        raise CliError(f"The topic '{topic}' has several types ({', '.join(types)}); pass one")
    return types[0]


def _subscription_qos(node, topic: str, args):
    from ..qos import adapted_qos, profile_from_args

    return profile_from_args(args, adapted_qos(node.get_publishers_info_by_topic(topic)))


def cmd_echo(args) -> int:
    topic = absolute_topic(args.topic_name)
    truncate = None if args.full_length else args.truncate_length
    accept = _compile_filter(args.filter_expr)
    if args.raw and (args.field or args.csv or accept):
        raise CliError("--raw cannot be combined with --field, --csv or --filter")
    state = {"count": 0, "error": None}

    def render(msg) -> str | None:
        if args.raw:
            return f"{bytes(msg)!r}\n---"
        if accept is not None and not accept(msg):
            return None
        value, type_str = msg, ""
        if args.field:
            try:
                value, type_str = get_field(msg, args.field)
            except FieldError as exc:
                raise CliError(f"Invalid field value '{args.field}': {exc}") from None
        if args.csv:
            return message_to_csv(value, truncate_length=truncate, no_arr=args.no_arr,
                                  no_str=args.no_str)
        if args.field:
            text = value_to_text(value, type_str=type_str, truncate_length=truncate,
                                 no_arr=args.no_arr, no_str=args.no_str,
                                 flow_style=args.flow_style)
        else:
            text = message_to_yaml(value, truncate_length=truncate, no_arr=args.no_arr,
                                   no_str=args.no_str, flow_style=args.flow_style)
        return text + "---"

    def callback(msg) -> None:
        if args.once and state["count"]:
            return
        try:
            text = render(msg)
        except CliError as exc:
            state["error"] = exc
            return
        if text is None:
            return
        state["count"] += 1
        print_flush(text)

    with ros_node(use_sim_time=args.use_sim_time) as node:
        type_name = _resolve_type(node, topic, args.message_type, args.spin_time)
        try:
            cls = interfaces.message_class(type_name)
        except interfaces.InterfaceError as exc:
            raise CliError(str(exc)) from None
        if args.message_type and not node.get_publishers_info_by_topic(topic):
            print(f"WARNING: topic [{topic}] does not appear to be published yet",
                  file=sys.stderr, flush=True)
        qos = _subscription_qos(node, topic, args)
        node.create_subscription(cls, topic, callback, qos, raw=args.raw)
        done = spin_until(node, lambda: state["error"] is not None
                          or (args.once and state["count"] > 0), args.timeout)
    if state["error"] is not None:
        raise state["error"]
    if args.timeout is not None and not done and state["count"] == 0:
        print(f"no message received on '{topic}' within {args.timeout:g} s", file=sys.stderr)
        return 1
    return 0


# ----------------------------------------------------------------------------- hz


class RateStats:
    """ros2cli's ``ROSTopicHz`` statistics over a window of arrival times (ns)."""

    def __init__(self, window: int) -> None:
        self.times: deque[int] = deque(maxlen=max(2, window + 1))
        self.total = 0
        self.reported_total = 0

    def add(self, stamp_ns: int) -> None:
        if self.times and stamp_ns < self.times[-1]:
            self.times.clear()  # time jumped back (sim reset): start over, as ros2cli does
        self.times.append(stamp_ns)
        self.total += 1

    @property
    def has_new(self) -> bool:
        return self.total != self.reported_total

    def report(self) -> str | None:
        """The two lines ros2cli prints, or None without new messages / enough samples."""
        if not self.has_new or len(self.times) < 2:
            return None
        self.reported_total = self.total
        stamps = list(self.times)
        deltas = [(b - a) * 1e-9 for a, b in zip(stamps, stamps[1:])]
        n = len(deltas)
        mean = sum(deltas) / n
        rate = 1.0 / mean if mean > 0 else 0.0
        std_dev = math.sqrt(sum((d - mean) ** 2 for d in deltas) / n)
        return (f"average rate: {rate:.3f}\n\tmin: {min(deltas):.3f}s max: {max(deltas):.3f}s "
                f"std dev: {std_dev:.5f}s window: {n + 1}")


def cmd_hz(args) -> int:
    from rclpy.clock import Clock, ClockType

    from .. import lean_wait

    topic = absolute_topic(args.topic_name)
    accept = _compile_filter(args.filter_expr)
    stats = RateStats(args.window)
    with ros_node(use_sim_time=args.use_sim_time) as node:
        type_name = _resolve_type(node, topic, None, args.spin_time)
        cls = interfaces.message_class(type_name)
        clock = Clock(clock_type=ClockType.STEADY_TIME) if args.wall_time else node.get_clock()

        def callback(msg) -> None:
            if accept is not None and not accept(msg):
                return
            stats.add(clock.now().nanoseconds)

        raw = accept is None
        qos = _subscription_qos(node, topic, _NoQos())
        qos.depth = max(qos.depth, _HZ_QUEUE_DEPTH)
        sub = node.create_subscription(cls, topic, callback, qos, raw=raw)
        # Lean waits (lean_wait) keep up with the stack's 500 Hz topics on a busy machine;
        # with --use-sim-time the node's /clock subscription needs the executor.
        waiter = lean_wait.LeanWaiter(node.context) if lean_wait.AVAILABLE and not args.use_sim_time else None
        next_report = [time.monotonic() + 1.0]
        while True:
            if waiter is None:
                spin_until(node, lambda: time.monotonic() >= next_report[0], None)
            else:
                while (remaining := next_report[0] - time.monotonic()) > 0:
                    waiter.wait_and_take([sub], remaining, lambda _sub, msg, _info: callback(msg), raw)
            next_report[0] += 1.0
            text = stats.report()
            if text is not None:
                print_flush(text)
            elif stats.total and not stats.has_new:
                print_flush("no new messages")


#: Queue depth of ``topic hz``'s subscription (at least): 0.2 s of a 500 Hz topic, so a
#: briefly starved process catches up instead of losing messages (which lowers the rate).
_HZ_QUEUE_DEPTH = 100


class _NoQos:
    qos_profile = qos_depth = qos_history = qos_reliability = qos_durability = None


# ----------------------------------------------------------------------------- pub


def cmd_pub(args) -> int:
    from rclpy.qos import QoSProfile

    from ..qos import profile_from_args

    topic = absolute_topic(args.topic_name)
    try:
        cls = interfaces.message_class(args.message_type)
        values = parse_yaml_values(args.values)
    except (interfaces.InterfaceError, FieldError) as exc:
        raise CliError(str(exc)) from None
    if args.rate <= 0:
        raise CliError("--rate must be positive")
    times = 1 if args.once else args.times
    wait_for = args.wait_matching_subscriptions
    if wait_for is None:
        wait_for = 1 if times else 0
    qos = profile_from_args(args, QoSProfile(depth=10))
    with ros_node("ros2cli_pub", use_sim_time=args.use_sim_time,
                  node_name=args.node_name) as node:
        def now():
            return node.get_clock().now().to_msg()

        def build():
            msg = cls()
            try:
                set_message_fields(msg, values, now=now)
            except FieldError as exc:
                raise CliError(f"Failed to populate field: {exc}") from None
            return msg

        build()  # validate the values before waiting
        publisher = node.create_publisher(cls, topic, qos)
        if wait_for > 0:
            print_flush(f"Waiting for at least {wait_for} matching subscription(s)...")
            if not spin_until(node, lambda: publisher.get_subscription_count() >= wait_for,
                              args.max_wait_time_secs):
                raise CliError(f"Timed out waiting for {wait_for} matching subscription(s) "
                               f"on '{topic}'")
        print_flush("publisher: beginning loop")
        count = 0
        period = 1.0 / args.rate
        next_time = [time.monotonic()]
        while True:
            msg = build()
            publisher.publish(msg)
            count += 1
            if args.print_nth and (count - 1) % args.print_nth == 0:
                print_flush(f"publishing #{count}: {msg!r}\n")
            if times and count >= times:
                break
            next_time[0] += period
            spin_until(node, lambda: time.monotonic() >= next_time[0], None)
        spin_until(node, lambda: False, args.keep_alive)
    return 0
