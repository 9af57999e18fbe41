"""Read rosbag2 bags (mcap or sqlite3), complete or left behind by a killed recorder.

    with BagReader("runs/trot_bag") as bag:
        print(bag.topics["/go2/lowstate"].count)
        for m in bag.messages(["/go2/lowstate"]):      # decoded: m.message
            print(m.timestamp, m.message.tick)

``BagReader.messages(decode=...)``: ``'auto'`` gives rclpy message objects when the
type is importable here (same classes as the live nodes) and rosbags dataclasses
otherwise (built from the message definitions stored in the bag); ``'rclpy'`` /
``'rosbags'`` force one; ``None`` yields the raw CDR bytes only.

A bag is *complete* when it was closed (``metadata.yaml`` written, mcap summary and
footer present).  A bag of a killed recorder (see ``bag_recorder``) has no
``metadata.yaml``; ``BagReader`` then reads the storage file itself: sqlite3 directly
(committed rows), mcap by scanning its records up to the last complete chunk.
``complete`` is False and ``problems`` says what was missing; ``reindex(path)`` rewrites
such a bag into a complete one (``ros2 bag reindex``).
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Iterator

from . import interfaces


class BagError(RuntimeError):
    """The path is not a readable bag; the message says why."""


@dataclass
class TopicSummary:
    name: str
    type: str
    count: int = 0
    serialization_format: str = "cdr"
    offered_qos: list = field(default_factory=list)
    msgdef: str = ""
    type_hash: str = ""


@dataclass
class BagMessage:
    topic: str
    type: str
    timestamp: int          # ns (the bag's receive timestamp)
    raw: bytes              # CDR bytes as recorded
    message: Any = None     # decoded message (None with decode=None)


def _storage_files(path: Path) -> list[Path]:
    if path.is_file():
        return [path]
    return sorted(p for pattern in ("*.mcap", "*.db3", "*.mcap.zstd", "*.db3.zstd")
                  for p in path.glob(pattern))


class BagReader:
    """A rosbag2 bag opened for reading; see the module docstring."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise BagError(f"Bag '{self.path}' does not exist")
        self.complete = True
        self.problems: list[str] = []
        self.topics: dict[str, TopicSummary] = {}
        self.storage_id = ""
        self.files: list[Path] = []
        self.ros_distro = ""
        self.custom_data: dict[str, str] = {}
        self.message_count = 0
        self.start_ns = 0
        self.end_ns = 0
        self._reader = None          # rosbags Reader (complete bags, raw sqlite3)
        self._typestore = None
        self._classes: dict[str, Any] = {}
        self._open()

    # -- opening

    def _open(self) -> None:
        from rosbags.rosbag2 import Reader

        metadata = self.path / "metadata.yaml"
        if self.path.is_dir() and metadata.exists():
            try:
                self._reader = Reader(self.path)
                self._reader.open()
            except Exception as exc:  # noqa: BLE001 - fall back to the storage file
                self._reader = None
                self.problems.append(f"cannot open with its metadata.yaml ({exc})")
            else:
                self._from_rosbags_reader()
                return
        elif self.path.is_dir():
            self.problems.append("metadata.yaml is missing (the recorder did not close the bag: "
                                 "killed?)")
        files = [f for f in _storage_files(self.path) if not f.name.endswith(".zstd")]
        if not files:
            raise BagError(f"'{self.path}' is not a bag: no metadata.yaml and no .mcap/.db3 file")
        self.complete = False if self.path.is_dir() else True
        storage_file = files[0]
        self.files = [storage_file]
        try:
            self._reader = Reader(storage_file)
            self._reader.open()
        except Exception as exc:  # noqa: BLE001
            self._reader = None
            if storage_file.suffix != ".mcap":
                raise BagError(f"cannot read '{storage_file}': {exc}") from None
            self.problems.append(f"mcap summary/footer missing ({exc}); data recovered by "
                                 f"scanning up to the last complete chunk")
            self.complete = False
            self._scan_mcap(storage_file)
            return
        self._from_rosbags_reader()

    def _from_rosbags_reader(self) -> None:
        reader = self._reader
        self.files = _storage_files(self.path)
        self.storage_id = "mcap" if self.files and ".mcap" in self.files[0].name else "sqlite3"
        self.message_count = reader.message_count
        if reader.message_count:
            self.start_ns = reader.start_time
            self.end_ns = reader.end_time - 1
        self.ros_distro = reader.ros_distro or ""
        self.custom_data = dict(getattr(reader.storage.metadata, "custom", None) or {})
        for conn in reader.connections:
            summary = self.topics.get(conn.topic)
            if summary is None:
                summary = self.topics[conn.topic] = TopicSummary(
                    conn.topic, conn.msgtype,
                    serialization_format=getattr(conn.ext, "serialization_format", "cdr"),
                    offered_qos=list(getattr(conn.ext, "offered_qos_profiles", []) or []),
                    msgdef=conn.msgdef.data if conn.msgdef else "", type_hash=conn.digest or "")
            summary.count += conn.msgcount

    def _scan_mcap(self, storage_file: Path) -> None:
        """Recover schemas, channels and message counts of an mcap file without footer."""
        from mcap.records import Channel, Message, Schema
        from mcap.stream_reader import StreamReader

        self.storage_id = "mcap"
        schemas: dict[int, Schema] = {}
        channels: dict[int, tuple[str, str]] = {}
        start, end, count = None, None, 0
        with storage_file.open("rb") as stream:
            try:
                for record in StreamReader(stream).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        schema = schemas.get(record.schema_id)
                        type_name = schema.name if schema else ""
                        channels[record.id] = (record.topic, type_name)
                        if record.topic not in self.topics:
                            self.topics[record.topic] = TopicSummary(
                                record.topic, type_name,
                                serialization_format=record.message_encoding,
                                offered_qos=_parse_qos(record.metadata.get(
                                    "offered_qos_profiles", "")),
                                msgdef=schema.data.decode() if schema else "")
                    elif isinstance(record, Message):
                        topic = channels.get(record.channel_id, ("", ""))[0]
                        if topic in self.topics:
                            self.topics[topic].count += 1
                        count += 1
                        start = record.log_time if start is None else min(start, record.log_time)
                        end = record.log_time if end is None else max(end, record.log_time)
            except Exception:  # noqa: BLE001 - the truncated end of the file
                pass
        for summary in self.topics.values():
            summary.type_hash = interfaces.type_hash(summary.type) if summary.type else ""
        self.message_count = count
        self.start_ns, self.end_ns = start or 0, end or 0

    # -- metadata

    @property
    def duration_ns(self) -> int:
        return max(0, self.end_ns - self.start_ns)

    @property
    def size_bytes(self) -> int:
        if self.path.is_file():
            return self.path.stat().st_size
        return sum(p.stat().st_size for p in self.path.iterdir() if p.is_file())

    # -- messages

    def messages(self, topics: Iterable[str] | None = None, *, start_ns: int | None = None,
                 stop_ns: int | None = None, decode: str | None = "auto") -> Iterator[BagMessage]:
        """Messages in time order (recovered mcap: in the order written)."""
        wanted = set(topics) if topics is not None else None
        if wanted is not None:
            unknown = wanted - set(self.topics)
            wanted &= set(self.topics)
            if unknown and not wanted:
                return
        if self._reader is not None:
            conns = [c for c in self._reader.connections
                     if wanted is None or c.topic in wanted]
            if not conns:
                return
            for conn, timestamp, raw in self._reader.messages(conns, start=start_ns, stop=stop_ns):
                yield self._make(conn.topic, conn.msgtype, timestamp, bytes(raw), decode)
            return
        from mcap.records import Message
        from mcap.stream_reader import StreamReader
        from mcap.records import Channel, Schema

        channels: dict[int, tuple[str, str]] = {}
        schemas: dict[int, str] = {}
        with self.files[0].open("rb") as stream:
            try:
                for record in StreamReader(stream).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                    elif isinstance(record, Message):
                        topic, type_name = channels.get(record.channel_id, ("", ""))
                        if wanted is not None and topic not in wanted:
                            continue
                        if start_ns is not None and record.log_time < start_ns:
                            continue
                        if stop_ns is not None and record.log_time >= stop_ns:
                            continue
                        yield self._make(topic, type_name, record.log_time, bytes(record.data),
                                         decode)
            except Exception as exc:  # noqa: BLE001
                from mcap.exceptions import McapError
                if not isinstance(exc, (McapError, EOFError, ValueError, IndexError)):
                    raise

    def _make(self, topic: str, type_name: str, timestamp: int, raw: bytes,
              decode: str | None) -> BagMessage:
        message = self.decode(type_name, raw, decode) if decode else None
        return BagMessage(topic, type_name, int(timestamp), raw, message)

    def decode(self, type_name: str, raw: bytes, mode: str = "auto") -> Any:
        """Deserialize CDR bytes of ``type_name`` (see the module docstring for ``mode``)."""
        if mode in ("auto", "rclpy"):
            cls = self._classes.get(type_name, False)
            if cls is False:
                try:
                    cls = interfaces.message_class(type_name)
                except interfaces.InterfaceError:
                    if mode == "rclpy":
                        raise
                    cls = None
                self._classes[type_name] = cls
            if cls is not None:
                from rclpy.serialization import deserialize_message

                return deserialize_message(raw, cls)
        if self._typestore is None:
            self._typestore = interfaces.typestore_for(
                [t.type for t in self.topics.values()],
                {t.type: t.msgdef for t in self.topics.values() if t.msgdef})
        return self._typestore.deserialize_cdr(raw, type_name)

    # -- context manager

    def close(self) -> None:
        if self._reader is not None:
            try:
                self._reader.close()
            except Exception:  # noqa: BLE001
                pass
            self._reader = None

    def __enter__(self) -> "BagReader":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _parse_qos(text: str) -> list:
    if not text:
        return []
    try:
        from rosbags.rosbag2.metadata import parse_qos
        from ruamel.yaml import YAML

        return list(parse_qos(YAML(typ="safe").load(text)))
    except Exception:  # noqa: BLE001
        return []


def read_messages(path: str | Path, topics: Iterable[str] | None = None,
                  decode: str | None = "auto") -> Iterator[BagMessage]:
    """Shortcut: iterate the messages of the bag at ``path``."""
    with BagReader(path) as bag:
        yield from bag.messages(topics, decode=decode)


def reindex(path: str | Path, storage: str | None = None) -> Path:
    """Rewrite an incomplete bag (killed recorder) into a complete one, in place.

    All recoverable messages are written to a new storage file with summary and
    ``metadata.yaml``; the old storage file is replaced.  A complete bag is left as is.
    Returns the bag directory.
    """
    from .bag_recorder import BagWriter

    path = Path(path)
    bag = BagReader(path)
    try:
        if bag.complete and (path / "metadata.yaml").exists():
            return path
        storage = storage or bag.storage_id
        tmp_root = path.parent / f".{path.name}.reindex"
        shutil.rmtree(tmp_root, ignore_errors=True)
        tmp_root.mkdir()
        new_bag = tmp_root / path.name
        writer = BagWriter(new_bag, storage, custom_data={"reindexed_from": bag.files[0].name})
        writer.open()
        for summary in bag.topics.values():
            writer.add_topic(summary.name, summary.type, summary.offered_qos,
                             msgdef=summary.msgdef or None, type_hash=summary.type_hash or None)
        for message in bag.messages(decode=None):
            writer.write(message.topic, message.timestamp, message.raw)
        writer.close()
        old_files = list(bag.files)
    finally:
        bag.close()
    for old in old_files:
        old.unlink(missing_ok=True)
    for produced in new_bag.iterdir():
        shutil.move(str(produced), str(path / produced.name))
    shutil.rmtree(tmp_root, ignore_errors=True)
    return path
