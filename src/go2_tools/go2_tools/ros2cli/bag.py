"""``ros2 bag``: record, info, play, reindex (rosbag2 format through rosbags).

See ``go2_tools.bag_recorder`` for what is recorded how (timestamps, QoS, flushing) and
``go2_tools.bag_reader`` for reading bags of a killed recorder.
"""

from __future__ import annotations

import re
import signal
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

from .. import interfaces
from ..bag_recorder import STORAGE_IDS, BagRecorder, default_bag_name
from ..bag_reader import BagError, BagReader, reindex
from ._common import CliError, absolute_topic, add_sim_time_argument, print_flush, ros_node


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("bag", help="Various rosbag related sub-commands",
                                   description="Various rosbag related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True

    p = verbs.add_parser("record", help="Record ROS data to a bag")
    p.add_argument("topics", nargs="*", metavar="TOPIC", help="List of topics to record")
    p.add_argument("-a", "--all", "--all-topics", dest="all", action="store_true",
                   help="Record all topics (topics that appear later are added)")
    p.add_argument("-e", "--regex", help="Record only topics matching the provided regular "
                                         "expression")
    p.add_argument("-x", "--exclude-regex", help="Exclude topics matching the regular expression")
    p.add_argument("--exclude-topics", nargs="+", default=[], metavar="TOPIC",
                   help="List of topics not being recorded")
    p.add_argument("--include-hidden-topics", action="store_true",
                   help="Record hidden topics as well (with --all / --regex)")
    p.add_argument("-o", "--output", help="Destination of the bagfile to create, defaults to a "
                                          "timestamped folder in the current directory")
    p.add_argument("-s", "--storage", default="mcap", choices=STORAGE_IDS,
                   help="Storage identifier to be used, defaults to 'mcap'")
    p.add_argument("--polling-interval", type=int, default=100, metavar="MS",
                   help="Time in ms to wait between querying available topics for recording "
                        "(default: 100)")
    p.add_argument("--no-discovery", action="store_true",
                   help="Disables topic auto discovery during recording: only topics present "
                        "at startup will be recorded")
    p.add_argument("--compression-mode", default="none", choices=("none", "file", "message"),
                   help="Choose mode of compression for the storage (default: none)")
    p.add_argument("--compression-format", default="zstd", choices=("zstd",),
                   help="Choose the compression format/algorithm")
    p.add_argument("--flush-interval", type=float, default=0.5, metavar="SEC",
                   help="(go2_tools extension) Make written data durable every SEC s, so a "
                        "killed recorder loses at most that much (default: 0.5)")
    p.add_argument("--duration", type=float, metavar="SEC",
                   help="(go2_tools extension) Stop recording after SEC seconds")
    add_sim_time_argument(p)
    p.set_defaults(func=cmd_record)

    p = verbs.add_parser("info", help="Print information about a bag to the screen")
    p.add_argument("bag_path", help="Bag to open")
    p.add_argument("-s", "--storage", choices=STORAGE_IDS,
                   help="Accepted for compatibility (the storage is detected)")
    p.set_defaults(func=cmd_info)

    p = verbs.add_parser("play", help="Play back ROS data from a bag")
    p.add_argument("bag_path", help="Bag to open")
    p.add_argument("-r", "--rate", type=float, default=1.0,
                   help="Rate at which to play back messages. Valid range > 0.0")
    p.add_argument("-l", "--loop", action="store_true",
                   help="Enables loop playback when playing a bagfile: it starts back at the "
                        "beginning on reaching the end and plays indefinitely")
    p.add_argument("--topics", nargs="+", default=None, metavar="TOPIC",
                   help="Topics to replay, separated by space. If none specified, all topics "
                        "will be replayed")
    p.add_argument("-e", "--regex", help="Play only topics matching the regular expression")
    p.add_argument("-x", "--exclude-regex", help="Exclude topics matching the regular expression")
    p.add_argument("-m", "--remap", nargs="+", default=[], metavar="OLD:=NEW",
                   help="List of topics to be remapped: in the form 'old_topic1:=new_topic1'")
    p.add_argument("--clock", type=float, nargs="?", const=40.0, default=0.0, metavar="HZ",
                   help="Publish to /clock at a specific frequency in Hz, to act as a ROS Time "
                        "Source (default when given: 40)")
    p.add_argument("-d", "--delay", type=float, default=0.0, metavar="SEC",
                   help="Sleep duration before play (each loop), in s")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="SEC",
                   help="Start the playback player this many seconds into the bag file")
    p.set_defaults(func=cmd_play)

    p = verbs.add_parser("reindex", help="Reconstruct metadata file for a bag (and, for mcap, "
                                         "its summary) after the recorder was killed")
    p.add_argument("bag_path", help="Bag to reindex")
    p.add_argument("-s", "--storage", choices=STORAGE_IDS,
                   help="Storage of the rewritten bag (default: the bag's own)")
    p.set_defaults(func=cmd_reindex)


# ----------------------------------------------------------------------------- record


class _StopFlag:
    """SIGINT/SIGTERM/SIGHUP set a flag; the spin loop then closes the bag in order."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._previous = {}

    def __enter__(self) -> "_StopFlag":
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            self._previous[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, _frame) -> None:
        self.signal = signum

    def __exit__(self, *exc) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)


def cmd_record(args) -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    topics = [absolute_topic(t) for t in args.topics]
    if not (args.all or topics or args.regex):
        raise CliError("Need to specify at least one option out of --all, --regex or topics")
    output = Path(args.output or default_bag_name())
    if output.exists():
        raise CliError(f"Output folder '{output}' already exists.")
    for pattern in (args.regex, args.exclude_regex):
        if pattern:
            try:
                re.compile(pattern)
            except re.error as exc:
                raise CliError(f"invalid regular expression '{pattern}': {exc}") from None
    with _StopFlag() as stop, ros_node(node_name="rosbag2_recorder",
                                       use_sim_time=args.use_sim_time) as node:
        logger = node.get_logger()
        recorder = BagRecorder(
            node, output, topics, all_topics=args.all, storage=args.storage, regex=args.regex,
            exclude_regex=args.exclude_regex, exclude_topics=args.exclude_topics,
            include_hidden_topics=args.include_hidden_topics,
            discovery_period=max(0.01, args.polling_interval / 1000.0),
            discovery=not args.no_discovery, flush_period=args.flush_interval,
            compression_mode=args.compression_mode, compression_format=args.compression_format,
            log=logger.info)
        if args.no_discovery:
            # Without periodic discovery, give DDS a moment to find the present topics.
            end = time.monotonic() + 1.0
            while time.monotonic() < end:
                rclpy.spin_once(node, timeout_sec=0.05)
        logger.info("Listening for topics...")
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        try:
            try:
                recorder.start(lean=True)
            except OSError as exc:
                raise CliError(f"cannot write the bag '{output}': {exc.strerror or exc}") from None
            logger.info(f"Recording to '{output}' ({args.storage})...")
            deadline = None if args.duration is None else time.monotonic() + args.duration
            while stop.signal is None and (deadline is None or time.monotonic() < deadline):
                recorder.spin_once(0.05, executor)
        finally:
            stats = recorder.stop()
        note = f" ({stats.dropped} received before /clock, not written)" if stats.dropped else ""
        logger.info(f"Recording stopped: {stats.message_count} messages on "
                    f"{len(stats.counts)} topics written to '{output}'{note}")
        for topic, reason in stats.skipped_types.items():
            logger.warning(f"not recorded: {topic}: {reason}")
    return 0


# ----------------------------------------------------------------------------- info


def _size(num: int) -> str:
    value = float(num)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if value < 1024 or unit == "GiB":
            return f"{value:.1f} {unit}" if unit != "B" else f"{num} B"
        value /= 1024
    return f"{num} B"


def _stamp(ns: int) -> str:
    moment = datetime.fromtimestamp(ns / 1e9, tz=timezone.utc).astimezone()
    return (f"{moment.strftime('%b')} {moment.day:2d} {moment.year} "
            f"{moment.strftime('%H:%M:%S')}.{ns % 1_000_000_000:09d} "
            f"({ns // 1_000_000_000}.{ns % 1_000_000_000:09d})")


def format_info(bag: BagReader) -> str:
    pad = 19
    lines = ["",
             "Files:".ljust(pad) + ", ".join(f.name for f in bag.files),
             "Bag size:".ljust(pad) + _size(bag.size_bytes),
             "Storage id:".ljust(pad) + bag.storage_id,
             "ROS Distro:".ljust(pad) + (bag.ros_distro or "unknown"),
             "Duration:".ljust(pad) + f"{bag.duration_ns / 1e9:.9f}s"]
    if bag.message_count:
        lines += ["Start:".ljust(pad) + _stamp(bag.start_ns),
                  "End:".ljust(pad) + _stamp(bag.end_ns)]
    lines.append("Messages:".ljust(pad) + str(bag.message_count))
    topics = list(bag.topics.values())
    if not topics:
        lines.append("Topic information: ")
    for i, t in enumerate(topics):
        head = "Topic information: " if i == 0 else " " * pad
        lines.append(f"{head}Topic: {t.name} | Type: {t.type} | Count: {t.count} | "
                     f"Serialization Format: {t.serialization_format}")
    lines += ["Service:".ljust(pad) + "0", "Service information: "]
    return "\n".join(lines)


def _open_bag(path: str) -> BagReader:
    try:
        return BagReader(path)
    except BagError as exc:
        raise CliError(str(exc)) from None


def cmd_info(args) -> int:
    with _open_bag(args.bag_path) as bag:
        if not bag.complete:
            print(f"WARNING: the bag '{args.bag_path}' was not closed properly (recorder "
                  f"killed?): {'; '.join(bag.problems)}.\n  Shown: what could be recovered. "
                  f"Run 'ros2 bag reindex {args.bag_path}' to rewrite it as a complete bag.",
                  file=sys.stderr, flush=True)
        print_flush(format_info(bag))
    return 0


def cmd_reindex(args) -> int:
    try:
        before = BagReader(args.bag_path)
    except BagError as exc:
        raise CliError(str(exc)) from None
    complete, count = before.complete, before.message_count
    before.close()
    if complete and (Path(args.bag_path) / "metadata.yaml").exists():
        print_flush(f"'{args.bag_path}' is complete already; nothing to do")
        return 0
    reindex(args.bag_path, args.storage)
    print_flush(f"Reindexed '{args.bag_path}': {count} messages recovered, metadata.yaml written")
    return 0


# ----------------------------------------------------------------------------- play


def _remaps(items: list[str]) -> dict[str, str]:
    result = {}
    for item in items:
        if ":=" not in item:
            raise CliError(f"invalid remap '{item}': use old_topic:=new_topic")
        old, new = item.split(":=", 1)
        result[absolute_topic(old)] = absolute_topic(new)
    return result


def cmd_play(args) -> int:
    from rosgraph_msgs.msg import Clock

    from ..qos import playback_qos

    if args.rate <= 0:
        raise CliError("--rate must be > 0")
    remap = _remaps(args.remap)
    include = re.compile(args.regex) if args.regex else None
    exclude = re.compile(args.exclude_regex) if args.exclude_regex else None
    with _open_bag(args.bag_path) as bag, ros_node(node_name="rosbag2_player") as node:
        logger = node.get_logger()
        if not bag.complete:
            logger.warning(f"bag not closed properly ({'; '.join(bag.problems)}); playing what "
                           f"was recovered")
        wanted = set(bag.topics)
        if args.topics is not None:
            requested = {absolute_topic(t) for t in args.topics}
            for missing in sorted(requested - wanted):
                logger.warning(f"topic '{missing}' is not in the bag")
            wanted &= requested
        wanted = {t for t in wanted if (include is None or include.search(t))
                  and not (exclude and exclude.search(t))}
        publishers = {}
        for topic in sorted(wanted):
            summary = bag.topics[topic]
            try:
                cls = interfaces.message_class(summary.type)
            except interfaces.InterfaceError as exc:
                logger.warning(f"not playing '{topic}': {exc}")
                continue
            publishers[topic] = node.create_publisher(cls, remap.get(topic, topic),
                                                      playback_qos(summary.offered_qos))
        if not publishers:
            raise CliError("nothing to play: no topic of the bag selected or available")
        clock_pub = node.create_publisher(Clock, "/clock", 10) if args.clock > 0 else None
        first = bag.start_ns + int(args.start_offset * 1e9)
        try:
            while True:
                if args.delay > 0:
                    time.sleep(args.delay)
                played = _play_once(bag, publishers, first, args.rate, clock_pub, args.clock)
                logger.info(f"played {played} messages")
                if not args.loop:
                    break
        except KeyboardInterrupt:
            pass
    return 0


def _play_once(bag: BagReader, publishers: dict, first_ns: int, rate: float, clock_pub,
               clock_hz: float) -> int:
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock

    wall_start = time.monotonic()
    clock_period = 1.0 / clock_hz if clock_pub is not None else None
    next_clock = wall_start

    def bag_now() -> int:
        return first_ns + int((time.monotonic() - wall_start) * rate * 1e9)

    def publish_clock() -> None:
        nonlocal next_clock
        ns = bag_now()
        clock_pub.publish(Clock(clock=Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)))
        next_clock += clock_period

    count = 0
    for message in bag.messages(list(publishers), start_ns=first_ns, decode=None):
        target = wall_start + (message.timestamp - first_ns) / 1e9 / rate
        while True:
            now = time.monotonic()
            if clock_pub is not None and now >= next_clock:
                publish_clock()
                continue
            if now >= target:
                break
            wake = target if clock_pub is None else min(target, next_clock)
            time.sleep(max(0.0, wake - now))
        publishers[message.topic].publish(message.raw)
        count += 1
    return count
