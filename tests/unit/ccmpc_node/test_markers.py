"""The plan markers (ccmpc_node.markers) from hand-made MPC outputs."""

from __future__ import annotations

import numpy as np
import pytest

from ccmpc_node.markers import FORCE_ARROW_M_PER_N, plan_markers
from visualization_msgs.msg import Marker


def _xyz(point):
    return [point.x, point.y, point.z]


def test_arrows_at_the_stance_feet_along_their_forces_and_the_com_path():
    feet = np.array([[0.2, -0.15, 0.02], [0.2, 0.15, 0.02], [-0.2, -0.15, 0.02], [-0.2, 0.15, 0.02]])
    grf = np.array([[1.0, 2.0, 75.0], [0, 0, 0], [0, 0, 0], [-3.0, 0.0, 70.0]])
    contact = np.array([True, False, False, True])
    states = np.zeros((10, 12))
    states[:, 3] = np.linspace(0.01, 0.1, 10)  # CoM x over the horizon
    states[:, 5] = 0.3
    array = plan_markers(grf, contact, feet, states, stamp=1.25)
    by_ns = {(m.ns, m.id): m for m in array.markers}
    fr = by_ns[("grf", 0)]
    assert fr.type == Marker.ARROW and fr.action == Marker.ADD and fr.header.frame_id == "odom"
    assert _xyz(fr.points[0]) == pytest.approx([0.2, -0.15, 0.02])
    # 75 N up at 2 mm/N: the tip 0.15 m above the foot
    assert _xyz(fr.points[1]) == pytest.approx([0.2 + 0.002, -0.15 + 0.004, 0.02 + 0.15])
    assert FORCE_ARROW_M_PER_N == 0.002
    assert by_ns[("grf", 1)].action == Marker.DELETE and by_ns[("grf", 2)].action == Marker.DELETE
    assert (fr.header.stamp.sec, fr.header.stamp.nanosec) == (1, 250_000_000)
    np.testing.assert_allclose([_xyz(p) for p in by_ns[("foot_refs", 0)].points], feet)
    path = by_ns[("com_plan", 0)]
    assert path.type == Marker.LINE_STRIP and len(path.points) == 10
    assert _xyz(path.points[-1]) == pytest.approx([0.1, 0.0, 0.3])


def test_a_fallback_without_a_plan_deletes_the_path():
    array = plan_markers(np.zeros((4, 3)), np.ones(4, bool), np.zeros((4, 3)), np.full((10, 12), np.nan), 0.0)
    path = next(m for m in array.markers if m.ns == "com_plan")
    assert path.action == Marker.DELETE and not path.points
