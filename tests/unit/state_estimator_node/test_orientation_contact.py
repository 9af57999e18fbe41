"""The rotations the estimator uses (go2_common.rotations) against scipy; contact probability by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from state_estimator_node.config import ContactConfig
from state_estimator_node.contact import contact_probability, stance_phase_from_time_left
from go2_common.rotations import (
    normalize_quaternion,
    projected_gravity,
    projected_gravity_z,
    quaternion_to_rotation_matrix,
    quaternion_to_rpy,
    rotation_and_unit_quaternion,
    skew,
)


def _wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    return np.array([w, x, y, z])


@pytest.mark.parametrize("seed", range(5))
def test_rotation_matrix_rpy_and_gravity_match_scipy(seed):
    rot = Rotation.random(random_state=seed)
    q = _wxyz(rot)
    np.testing.assert_allclose(quaternion_to_rotation_matrix(q), rot.as_matrix(), atol=1e-12)
    # Non-unit input is normalised.
    np.testing.assert_allclose(quaternion_to_rotation_matrix(3.0 * q), rot.as_matrix(), atol=1e-12)
    yaw, pitch, roll = rot.as_euler("ZYX")  # intrinsic Z-Y'-X'' = R = Rz Ry Rx
    np.testing.assert_allclose(quaternion_to_rpy(q), [roll, pitch, yaw], atol=1e-9)
    g = rot.inv().apply([0.0, 0.0, -1.0])
    np.testing.assert_allclose(projected_gravity(q), g, atol=1e-12)
    np.testing.assert_allclose(projected_gravity(2.0 * q), g, atol=1e-12)
    assert projected_gravity_z(q) == pytest.approx(g[2], abs=1e-12)
    R, qn = rotation_and_unit_quaternion(-2.0 * q)
    np.testing.assert_allclose(R, rot.as_matrix(), atol=1e-12)
    assert np.linalg.norm(qn) == pytest.approx(1.0)


def test_hand_values():
    # 90 deg yaw: body x -> world y.
    q = [math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)]
    np.testing.assert_allclose(quaternion_to_rotation_matrix(q) @ [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(quaternion_to_rpy(q), [0.0, 0.0, math.pi / 2], atol=1e-15)
    # 60 deg roll: projected gravity z = -cos 60 = -0.5, y = -sin 60... rotated into the body.
    q = [math.cos(math.pi / 6), math.sin(math.pi / 6), 0.0, 0.0]
    np.testing.assert_allclose(projected_gravity(q), [0.0, -math.sin(math.pi / 3), -0.5], atol=1e-15)
    np.testing.assert_allclose(skew([1.0, 2.0, 3.0]) @ [4.0, 5.0, 6.0], np.cross([1, 2, 3], [4, 5, 6]))


@pytest.mark.parametrize("bad", [[0, 0, 0, 0], [np.nan, 1, 0, 0], [np.inf, 0, 0, 0]])
def test_bad_quaternion_raises_value_error(bad):
    with pytest.raises(ValueError):
        normalize_quaternion(bad)
    with pytest.raises(ValueError):
        quaternion_to_rotation_matrix(bad)


def test_contact_probability_by_hand():
    cfg = ContactConfig(force_low_N=5.0, force_high_N=30.0, schedule_weight=0.5, trust_window=0.2)
    sched = [1.0, 0.0, 1.0, 0.0]
    force = [40.0, 3.0, 17.5, 17.5]
    # No phase: p = 0.5 sched + 0.5 clip((F - 5) / 25)
    np.testing.assert_allclose(contact_probability(sched, force, None, cfg), [1.0, 0.0, 0.75, 0.25])
    # Phase 0.1 into stance with a 0.2 window: schedule trust 0.5; 0.9: 0.5; 0.5: 1.
    phase = [0.1, np.nan, 0.9, np.nan]
    np.testing.assert_allclose(contact_probability(sched, force, phase, cfg), [0.75, 0.0, 0.5, 0.25])
    phase = [0.5, np.nan, 0.05, np.nan]
    np.testing.assert_allclose(contact_probability(sched, force, phase, cfg), [1.0, 0.0, 0.5 * 0.25 + 0.25, 0.25])
    # Schedule only / force only / neither.
    np.testing.assert_allclose(contact_probability(sched, None, None, cfg), sched)
    np.testing.assert_allclose(contact_probability(None, force, None, cfg), [1.0, 0.0, 0.5, 0.5])
    np.testing.assert_allclose(contact_probability(None, None, None, cfg), [1.0] * 4)
    # A non-finite force falls back to the schedule (or the fallback) for that foot.
    np.testing.assert_allclose(contact_probability(sched, [np.nan, 3.0, 40.0, 0.0], None, cfg), [1.0, 0.0, 1.0, 0.0])
    np.testing.assert_allclose(contact_probability(None, [np.nan, 3.0, 40.0, 0.0], None, cfg), [1.0, 0.0, 1.0, 0.0])
    # Disabled sources.
    np.testing.assert_allclose(contact_probability(sched, force, None, ContactConfig(use_schedule=False)), [1.0, 0.0, 0.5, 0.5])
    assert contact_probability(sched, force).shape == (4,)


def test_stance_phase_from_time_left():
    np.testing.assert_allclose(
        stance_phase_from_time_left([1, 0, 1, 1], [0.15, 0.1, 0.0, 0.3], 0.2),
        [0.25, np.nan, 1.0, 0.0],
    )


def test_contact_config_validation():
    with pytest.raises(ValueError):
        ContactConfig(force_low_N=10.0, force_high_N=5.0)
    with pytest.raises(ValueError):
        ContactConfig(schedule_weight=1.5)
    with pytest.raises(ValueError):
        ContactConfig(trust_window=0.6)
