"""rosbag2 recording with rclpy + rosbags (no rosbag2 wheel exists).

``BagWriter`` is a thread-safe wrapper of ``rosbags.rosbag2.Writer`` (mcap, the Jazzy
default, or sqlite3) that registers each topic with its complete message definition
(``interfaces.full_message_definition``: the installed .msg texts, so readers without
the package -- Foxglove, the mcap CLI, rosbags -- decode custom go2_msgs types) and its
RIHS01 type hash, and that flushes regularly.

``BagRecorder(node, output_dir, topics=[...] | all_topics=True, storage='mcap')`` records
on an existing node, so it can run inside another process (bringup) or in
``ros2 bag record``.  ``start()`` subscribes, ``stop()`` closes the bag (also as a
context manager); the node must be spun by its owner (any executor: writes are
locked), or, with ``start(lean=True)``, by ``spin_once`` (see below).  ``stop()`` must run before the process exits, e.g. from a SIGINT/SIGTERM
handler -- without it the bag is left as after a kill (see below).

Behaviour, and what differs from rosbag2:

* Queue depth: 1000 messages per topic (2 s of a 500 Hz topic), so that a recorder
  that is briefly starved of CPU -- it runs below the control nodes -- catches up
  instead of losing messages (a reliable KEEP_LAST reader drops the oldest when full;
  at depth 100 a lockstep run under SCHED_FIFO lost 1-3 % of /lowstate).
* ``spin_once`` (lean mode, what ``ros2 bag record`` uses): rclpy's executor costs
  0.2-0.5 ms of Python per message (each ``spin_once`` rebuilds its wait set), which
  at the stack's ~1500 messages/s made the recorder one of its busiest processes.
  ``spin_once`` waits on an rcl wait set holding only the recorder's subscriptions,
  takes every ready message and runs discovery and flushing on its own schedule.
  With ``use_sim_time`` the node's ``/clock`` subscription needs the executor, so
  there the executor spins instead (rclpy's wait-set binding missing: likewise).

* Subscriptions use ``raw=True``: rclpy hands over the CDR bytes, which are written
  unchanged (no deserialization cost).  QoS is adapted to the publishers (reliable only
  if all are, transient-local only if all are) and their offered profiles are stored in
  the bag metadata, as rosbag2 does.
* A topic is subscribed once it has a publisher; topics are re-discovered every
  ``discovery_period`` s (rosbag2's ``--polling-interval``), so topics that appear later
  are recorded.  Unlike rosbag2, a subscription whose QoS a later publisher does not
  offer is replaced (checked every ``QOS_CHECK_PERIOD_S``): a ``ros2 topic pub
  /cmd_vel`` (volatile) next to bringup's latched /cmd_vel publisher was otherwise not
  matched and its messages were missing from the bag.  The new subscription is made
  before the old one goes, so a message in flight then may be written twice; the bag
  metadata keeps the offered profiles seen at the first subscription.  Types that are
  not importable in this environment are skipped with a warning (rclpy needs the type
  support even for raw subscriptions).
* Timestamps: receive time on the node's clock (``node.get_clock().now()``), as rosbag2
  does.  That is system time unless the node has ``use_sim_time`` (``ros2 bag record
  --use-sim-time``), then it is the ``/clock`` time; while sim time is still 0 (no
  ``/clock`` received yet) messages are not written but counted as ``dropped``.  An
  automatic switch on the presence of ``/clock`` is deliberately not done: the clock
  source would change in the middle of a bag when the simulator starts after the
  recorder.
* Crash safety: every ``flush_period`` s the pending data is made durable for a process
  kill: mcap -- the open chunk is closed (chunk + message index records written) and
  the file flushed; sqlite3 -- the transaction is committed.  A SIGKILLed recorder
  loses at most the last ``flush_period`` of data; its bag has no ``metadata.yaml`` and
  (mcap) no summary/footer.  ``bag_reader.BagReader`` reads such a bag by scanning the
  storage file and ``bag_reader.reindex`` rewrites it into a complete bag
  (``ros2 bag reindex``).
"""

from __future__ import annotations

import re
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

from . import interfaces, lean_wait

STORAGE_IDS = ("mcap", "sqlite3")
#: How often the recorder checks that every publisher of a recorded topic matches its
#: subscription's QoS, s (each check queries the graph once per topic).
QOS_CHECK_PERIOD_S = 1.0


def _storage_plugin(storage: str):
    from rosbags.rosbag2.enums import StoragePlugin

    try:
        return {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}[storage]
    except KeyError:
        raise ValueError(f"unknown storage '{storage}': use one of {', '.join(STORAGE_IDS)}") \
            from None


def default_bag_name() -> str:
    """``rosbag2_YYYY_MM_DD-HH_MM_SS``, the default output folder of ``ros2 bag record``."""
    return time.strftime("rosbag2_%Y_%m_%d-%H_%M_%S")


class BagWriter:
    """A rosbag2 bag being written (thread-safe); see the module docstring."""

    def __init__(self, path: str | Path, storage: str = "mcap", *,
                 compression_mode: str = "none", compression_format: str = "zstd",
                 custom_data: dict[str, str] | None = None) -> None:
        from rosbags.rosbag2 import Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

        self.path = Path(path)
        self.storage = storage
        if self.path.exists():
            raise FileExistsError(f"Output folder '{self.path}' already exists.")
        self._writer = Writer(self.path, version=9, storage_plugin=_storage_plugin(storage))
        if compression_mode and compression_mode != "none":
            self._writer.set_compression(CompressionMode[compression_mode.upper()],
                                         CompressionFormat[compression_format.upper()])
        for key, value in (custom_data or {}).items():
            self._writer.set_custom_data(key, str(value))
        self._lock = threading.Lock()
        self._connections: dict[str, object] = {}
        self.counts: dict[str, int] = {}
        self.types: dict[str, str] = {}
        self._dirty = False
        self._open = False
        self._closed = False

    # -- lifecycle

    def open(self) -> "BagWriter":
        with self._lock:
            self._writer.open()
            self._open = True
        return self

    def close(self) -> None:
        """Write the index/summary and metadata.yaml; idempotent."""
        with self._lock:
            if self._open and not self._closed:
                self._closed = True
                self._writer.close()

    @property
    def is_open(self) -> bool:
        return self._open and not self._closed

    def __enter__(self) -> "BagWriter":
        return self.open()

    def __exit__(self, *exc) -> None:
        self.close()

    # -- content

    def add_topic(self, topic: str, type_name: str, offered_qos: Iterable = (),
                  msgdef: str | None = None, type_hash: str | None = None) -> None:
        """Register ``topic``; the definition comes from the installed .msg files."""
        type_name = interfaces.normalize_type(type_name)
        if msgdef is None:
            msgdef = interfaces.full_message_definition(type_name)
        if type_hash is None:
            type_hash = interfaces.type_hash(type_name)
        with self._lock:
            if topic in self._connections:
                return
            self._connections[topic] = self._writer.add_connection(
                topic, type_name, msgdef=msgdef, rihs01=type_hash or "unknown",
                offered_qos_profiles=list(offered_qos))
            self.counts[topic] = 0
            self.types[topic] = type_name

    def has_topic(self, topic: str) -> bool:
        return topic in self._connections

    def write(self, topic: str, timestamp_ns: int, data: bytes) -> None:
        with self._lock:
            if not self.is_open:
                return
            self._writer.write(self._connections[topic], int(timestamp_ns), data)
            self.counts[topic] += 1
            self._dirty = True

    def flush(self) -> None:
        """Make everything written so far survive a kill of this process."""
        with self._lock:
            if not self.is_open or not self._dirty:
                return
            storage = self._writer.storage
            if self.storage == "mcap":
                # rosbags buffers the open chunk in memory until it reaches 1 MiB.
                if storage.chunk.msgs:
                    storage.close_chunk()
                storage.bio.flush()
            else:
                storage.conn.commit()
            self._dirty = False

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


@dataclass
class RecorderStats:
    """What a recorder did; ``counts`` per topic, ``dropped`` before the clock was valid."""

    path: Path
    counts: dict[str, int] = field(default_factory=dict)
    types: dict[str, str] = field(default_factory=dict)
    dropped: int = 0
    skipped_types: dict[str, str] = field(default_factory=dict)

    @property
    def message_count(self) -> int:
        return sum(self.counts.values())


def is_hidden(name: str) -> bool:
    return any(part.startswith("_") for part in name.split("/") if part)


class BagRecorder:
    """Record topics of the ROS graph into a rosbag2 bag, on an existing rclpy node."""

    def __init__(self, node, output_dir: str | Path, topics: Iterable[str] | None = None, *,
                 all_topics: bool = False, storage: str = "mcap", regex: str | None = None,
                 exclude_regex: str | None = None, exclude_topics: Iterable[str] = (),
                 include_hidden_topics: bool = False, discovery_period: float = 0.1,
                 discovery: bool = True, flush_period: float = 0.5, qos_depth: int = 1000,
                 compression_mode: str = "none", compression_format: str = "zstd",
                 log: Callable[[str], None] | None = None) -> None:
        self.node = node
        self.path = Path(output_dir)
        self.topics = {self._absolute(t) for t in (topics or [])}
        self.all_topics = all_topics
        self.regex = re.compile(regex) if regex else None
        self.exclude_regex = re.compile(exclude_regex) if exclude_regex else None
        self.exclude_topics = {self._absolute(t) for t in exclude_topics}
        if not (self.topics or self.all_topics or self.regex):
            raise ValueError("nothing to record: give topics, all_topics=True or a regex")
        self.include_hidden_topics = include_hidden_topics
        self.discovery_period = discovery_period
        self.discovery = discovery
        self.flush_period = flush_period
        self.qos_depth = qos_depth
        self.storage = storage
        _storage_plugin(storage)
        self._compression = (compression_mode, compression_format)
        self._log = log or (lambda text: node.get_logger().info(text))
        self._writer: BagWriter | None = None
        self._subscriptions: dict[str, object] = {}
        self._timers: list = []
        self._skipped: dict[str, str] = {}
        self._dropped = 0
        self._lock = threading.Lock()
        self._stopped = False
        self._lean = False
        self._waiter: lean_wait.LeanWaiter | None = None  # lean mode (spin_once)
        self._next_discovery = self._next_flush = 0.0
        self._next_qos_check = 0.0

    @staticmethod
    def _absolute(name: str) -> str:
        return name if name.startswith("/") else "/" + name

    # -- lifecycle

    def start(self, lean: bool = False) -> "BagRecorder":
        """Open the bag and subscribe.  ``lean``: the caller serves the recorder with
        ``spin_once`` (no timers; discovery and flushing happen there)."""
        from rclpy.clock import Clock, ClockType

        sim = self._uses_sim_time()
        self._writer = BagWriter(
            self.path, self.storage, compression_mode=self._compression[0],
            compression_format=self._compression[1],
            custom_data={"recorder": "go2_tools.bag_recorder",
                         "timestamps": "receive time, node clock ("
                                       + ("sim time /clock" if sim else "system time") + ")"})
        self._writer.open()
        self._lean = lean
        if lean:
            self.discover()
            self._next_discovery = time.monotonic() + self.discovery_period
            self._next_flush = time.monotonic() + self.flush_period
            return self
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        if self.discovery:
            self._timers.append(self.node.create_timer(self.discovery_period, self.discover,
                                                       clock=steady))
        self._timers.append(self.node.create_timer(self.flush_period, self.flush, clock=steady))
        self.discover()
        return self

    def stop(self) -> RecorderStats:
        """Unsubscribe and close the bag (metadata.yaml, mcap summary); idempotent."""
        with self._lock:
            if not self._stopped:
                self._stopped = True
                # The bag first: it is complete even if a DDS teardown below hangs (Fast DDS
                # 2.14 can deadlock destroying an entity while a participant that just
                # exited is being removed), and the process is then killed.  A message that
                # still comes in meanwhile is dropped (BagWriter.write on a closed bag).
                if self._writer is not None:
                    self._writer.close()
                for timer in self._timers:
                    self.node.destroy_timer(timer)
                for sub in self._subscriptions.values():
                    self.node.destroy_subscription(sub)
                self._timers.clear()
        return self.stats

    def flush(self) -> None:
        if self._writer is not None:
            self._writer.flush()

    def spin_once(self, timeout_s: float, executor=None) -> int:
        """Lean mode: wait up to ``timeout_s`` for recorded messages, write them, return
        how many; also rediscover topics and flush when due.

        ``executor`` (one that has the node) is spun instead of the lean wait where
        that is needed: with ``use_sim_time`` (the node's /clock subscription) or
        without rclpy's wait-set binding."""
        if not self._lean:
            raise RuntimeError("spin_once needs start(lean=True)")
        now = time.monotonic()
        if self.discovery and now >= self._next_discovery:
            self._next_discovery = now + self.discovery_period
            self.discover()
        if now >= self._next_flush:
            self._next_flush = now + self.flush_period
            self.flush()
        if not lean_wait.AVAILABLE or self._uses_sim_time():
            if executor is None:
                raise ValueError("spin_once needs the node's executor here "
                                 "(use_sim_time, or no rclpy wait-set binding)")
            executor.spin_once(timeout_sec=timeout_s)
            return 0
        with self._lock:
            subs = list(self._subscriptions.values())
        if not subs:
            time.sleep(timeout_s)
            return 0
        if self._waiter is None:
            self._waiter = lean_wait.LeanWaiter(self.node.context)
        return self._waiter.wait_and_take(subs, timeout_s, lambda sub, data, _info: sub.callback(data))

    @property
    def stats(self) -> RecorderStats:
        writer = self._writer
        return RecorderStats(self.path, dict(writer.counts) if writer else {},
                             dict(writer.types) if writer else {}, self._dropped,
                             dict(self._skipped))

    def __enter__(self) -> "BagRecorder":
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    @property
    def subscribed_topics(self) -> list[str]:
        return sorted(self._subscriptions)

    def _uses_sim_time(self) -> bool:
        try:
            return bool(self.node.get_parameter("use_sim_time").value)
        except Exception:  # noqa: BLE001
            return False

    # -- discovery

    def _wanted(self, topic: str) -> bool:
        if topic in self.exclude_topics:
            return False
        if self.exclude_regex and self.exclude_regex.search(topic):
            return False
        if topic in self.topics:
            return True
        if not self.include_hidden_topics and is_hidden(topic):
            return False
        if self.all_topics:
            return True
        return bool(self.regex and self.regex.search(topic))

    def discover(self) -> None:
        """Subscribe to wanted topics that have appeared (with a publisher) since last time."""
        with self._lock:
            if self._stopped:
                return
            for topic, types in self.node.get_topic_names_and_types():
                if topic in self._subscriptions or topic in self._skipped or not self._wanted(topic):
                    continue
                publishers = self.node.get_publishers_info_by_topic(topic)
                if not publishers:
                    continue  # subscribe once a publisher exists, so QoS can be adapted
                self._subscribe(topic, types, publishers)
            now = time.monotonic()
            if now >= self._next_qos_check:
                self._next_qos_check = now + QOS_CHECK_PERIOD_S
                for topic in list(self._subscriptions):
                    self._readapt(topic)

    def _readapt(self, topic: str) -> None:
        """Replace ``topic``'s subscription if a publisher does not offer its QoS."""
        from .qos import adapted_qos, refused_by

        old = self._subscriptions[topic]
        publishers = self.node.get_publishers_info_by_topic(topic)
        refused = refused_by(old.qos_profile, publishers)
        if not refused:
            return
        qos = adapted_qos(publishers, depth=self.qos_depth)
        self._subscriptions[topic] = self.node.create_subscription(old.msg_type, topic, old.callback,
                                                                   qos, raw=True)
        self.node.destroy_subscription(old)
        self._log(f"Re-subscribed to topic '{topic}' with {qos.reliability.name.lower()} / "
                  f"{qos.durability.name.lower()} QoS: a new publisher does not offer "
                  f"the {' and '.join(refused)} of the old subscription")

    def _subscribe(self, topic: str, types: list[str], publishers) -> None:
        from .qos import adapted_qos, to_rosbags

        type_name = types[0]
        if len(types) > 1:
            self._log(f"topic '{topic}' has several types {types}; recording {type_name}")
        try:
            cls = interfaces.message_class(type_name)
            self._writer.add_topic(topic, type_name,
                                   offered_qos=[to_rosbags(p.qos_profile) for p in publishers])
        except Exception as exc:  # noqa: BLE001 - one bad topic must not stop the recording
            self._skipped[topic] = str(exc)
            self._log(f"not recording '{topic}' ({type_name}): {exc}")
            return
        qos = adapted_qos(publishers, depth=self.qos_depth)
        clock = self.node.get_clock()
        writer = self._writer

        def callback(data: bytes, _topic=topic) -> None:
            stamp = clock.now().nanoseconds
            if stamp <= 0:
                self._dropped += 1  # sim time before the first /clock
                return
            writer.write(_topic, stamp, data)

        self._subscriptions[topic] = self.node.create_subscription(cls, topic, callback, qos,
                                                                   raw=True)
        self._log(f"Subscribed to topic '{topic}'")
