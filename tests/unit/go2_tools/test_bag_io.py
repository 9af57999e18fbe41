"""Bag writing/reading without DDS: BagWriter -> BagReader, killed-recorder recovery, reindex.

A "killed" recorder is simulated by copying the bag directory while the writer is still
open, right after ``flush()`` -- what a SIGKILL at that moment leaves on disk.
"""

from __future__ import annotations

import shutil

import pytest

pytest.importorskip("go2_msgs.msg", reason="needs the built workspace (run via scripts/test.py)")

from go2_msgs.msg import LowState  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402

from go2_tools.bag_reader import BagError, BagReader, reindex  # noqa: E402
from go2_tools.bag_recorder import BagWriter  # noqa: E402

T0 = 1_700_000_000_000_000_000


def _write(writer: BagWriter, first: int, last: int) -> None:
    for i in range(first, last):
        msg = LowState()
        msg.tick = i
        msg.motor_state[3].q = 0.01 * i
        writer.write("/lowstate", T0 + i * 2_000_000, serialize_message(msg))
        if i % 10 == 0:
            writer.write("/chatter", T0 + i * 2_000_000, serialize_message(String(data=f"m{i}")))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_roundtrip_kill_recovery_and_reindex(tmp_path, storage):
    bag_dir, killed = tmp_path / "bag", tmp_path / "killed"
    writer = BagWriter(bag_dir, storage).open()
    writer.add_topic("/lowstate", "go2_msgs/msg/LowState")
    writer.add_topic("/chatter", "std_msgs/String")
    _write(writer, 0, 100)
    writer.flush()
    shutil.copytree(bag_dir, killed)  # the state a SIGKILL would leave now
    _write(writer, 100, 150)
    writer.close()

    with BagReader(bag_dir) as bag:
        assert bag.complete and not bag.problems and bag.storage_id == storage
        assert bag.topics["/lowstate"].count == 150 and bag.topics["/chatter"].count == 15
        assert bag.topics["/lowstate"].type_hash.startswith("RIHS01_")
        assert "MSG: go2_msgs/MotorState" in bag.topics["/lowstate"].msgdef
        ticks = [m.message.tick for m in bag.messages(["/lowstate"])]
        assert ticks == list(range(150))
        # decoding from the bag's own definitions (no rclpy class needed)
        decoded = next(iter(bag.messages(["/lowstate"], decode="rosbags"))).message
        assert decoded.tick == 0 and decoded.__msgtype__ == "go2_msgs/msg/LowState"
        assert bag.duration_ns == 149 * 2_000_000

    with BagReader(killed) as bag:
        assert not bag.complete and any("metadata.yaml" in p for p in bag.problems)
        assert bag.topics["/lowstate"].count == 100  # everything up to the flush survived
        assert [m.message.tick for m in bag.messages(["/lowstate"])] == list(range(100))
        assert [m.message.data for m in bag.messages(["/chatter"])][:2] == ["m0", "m10"]

    reindex(killed)
    assert (killed / "metadata.yaml").exists()
    with BagReader(killed) as bag:
        assert bag.complete and bag.message_count == 110
        assert [m.message.tick for m in bag.messages(["/lowstate"])][-1] == 99


def test_mcap_readable_by_mcap_package(tmp_path):
    from mcap.reader import make_reader

    with BagWriter(tmp_path / "b", "mcap") as writer:
        writer.add_topic("/lowstate", "go2_msgs/msg/LowState")
        writer.add_topic("/chatter", "std_msgs/msg/String")
        _write(writer, 0, 20)
    with open(tmp_path / "b" / "b.mcap", "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        schemas = {s.name: s for s in summary.schemas.values()}
        assert schemas["go2_msgs/msg/LowState"].encoding == "ros2msg"
        assert b"MotorState[12] motor_state" in schemas["go2_msgs/msg/LowState"].data
        assert {c.topic for c in summary.channels.values()} == {"/lowstate", "/chatter"}
        assert all(c.message_encoding == "cdr" for c in summary.channels.values())
        stamps = [message.log_time for _, channel, message in reader.iter_messages()
                  if channel.topic == "/lowstate"]
    assert len(stamps) == 20 and stamps == sorted(stamps)


def test_not_a_bag(tmp_path):
    with pytest.raises(BagError, match="not a bag"):
        BagReader(tmp_path)
    with pytest.raises(BagError, match="does not exist"):
        BagReader(tmp_path / "missing")
    (tmp_path / "x").mkdir()
    with pytest.raises(FileExistsError, match="already exists"):
        BagWriter(tmp_path / "x")
