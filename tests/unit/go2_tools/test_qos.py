"""go2_tools.qos: the subscription profile adapted to publishers, and which policies a
publisher refuses (DDS request-vs-offered matching: RELIABLE needs a reliable writer,
TRANSIENT_LOCAL a transient-local one)."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from go2_tools.qos import adapted_qos, refused_by  # noqa: E402


def _endpoint(reliability, durability):
    return SimpleNamespace(qos_profile=QoSProfile(depth=1, reliability=reliability, durability=durability))


LATCHED = _endpoint(ReliabilityPolicy.RELIABLE, DurabilityPolicy.TRANSIENT_LOCAL)
PLAIN = _endpoint(ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE)
SENSOR = _endpoint(ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)


def test_adapted_qos_takes_what_every_publisher_offers():
    latched = adapted_qos([LATCHED])
    assert (latched.reliability, latched.durability) == (ReliabilityPolicy.RELIABLE,
                                                         DurabilityPolicy.TRANSIENT_LOCAL)
    mixed = adapted_qos([LATCHED, PLAIN, SENSOR], depth=7)
    assert (mixed.reliability, mixed.durability, mixed.depth) == (ReliabilityPolicy.BEST_EFFORT,
                                                                  DurabilityPolicy.VOLATILE, 7)


def test_refused_by_names_the_unmatched_policies():
    latched_reader = adapted_qos([LATCHED])
    assert refused_by(latched_reader, [LATCHED]) == []
    assert refused_by(latched_reader, [LATCHED, PLAIN]) == ["durability"]
    assert refused_by(latched_reader, [SENSOR]) == ["reliability", "durability"]
    # What adapted_qos picks for a set of publishers is refused by none of them.
    for publishers in ([LATCHED, PLAIN], [PLAIN, SENSOR], [LATCHED, SENSOR]):
        assert refused_by(adapted_qos(publishers), publishers) == []
