"""Rotation conversions: hand-worked cases, round trips, and quaternion_to_rpy (matrix-free)
equal to the rotation-matrix path bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common.rotations import (quaternion_to_rotation_matrix, quaternion_to_rpy,
                                  rotation_matrix_to_quaternion, rotation_matrix_to_rpy,
                                  rpy_to_quaternion, rpy_to_rotation_matrix)


def test_quaternion_to_rpy_is_bit_identical_to_the_matrix_path():
    rng = np.random.default_rng(1)
    quats = [rng.normal(size=4) * rng.uniform(1e-6, 1e3) for _ in range(3000)]
    quats += [rpy_to_quaternion(rng.uniform(-4, 4, 3)) for _ in range(1000)]
    quats += [np.array(q, float) for q in ([1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1],
                                           [0.5, 0.5, 0.5, 0.5], [0.5, -0.5, 0.5, -0.5],
                                           [1, 0, 1e-12, 0], [np.sqrt(0.5), 0, np.sqrt(0.5), 0])]
    quats.append(np.array([1, 0, 0, 0], np.float32))
    for q in quats:
        expected = rotation_matrix_to_rpy(quaternion_to_rotation_matrix(q))
        got = quaternion_to_rpy(q)
        assert got.dtype == expected.dtype and got.shape == (3,)
        assert got.tobytes() == expected.tobytes(), (q, got, expected)


@pytest.mark.parametrize("bad", [np.zeros(4), [np.nan, 0, 0, 1], [np.inf, 0, 0, 0], [1e-10, 0, 0, 0]])
def test_quaternion_to_rpy_refuses_what_the_matrix_path_refuses(bad):
    with pytest.raises(ValueError):
        quaternion_to_rotation_matrix(bad)
    with pytest.raises(ValueError):
        quaternion_to_rpy(bad)


def test_rpy_to_rotation_matrix_hand_worked():
    # yaw 90 deg: base x -> world y, base y -> world -x.
    np.testing.assert_allclose(rpy_to_rotation_matrix([0, 0, np.pi / 2]),
                               [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    # pitch 90 deg (nose down): base x -> world -z.
    np.testing.assert_allclose(rpy_to_rotation_matrix([0, np.pi / 2, 0]) @ [1, 0, 0], [0, 0, -1], atol=1e-15)
    # roll 90 deg: base y -> world z.
    np.testing.assert_allclose(rpy_to_rotation_matrix([np.pi / 2, 0, 0]) @ [0, 1, 0], [0, 0, 1], atol=1e-15)


@pytest.mark.parametrize("rpy", [(0.0, 0.0, np.pi / 2), (0.1, -0.2, 2.5), (np.pi, 0.0, 0.0),
                                 (0.0, 0.0, np.pi), (np.pi, 0.0, np.pi / 2), (-3.0, 1.2, -2.9)])
def test_rotation_matrix_to_quaternion_matches_the_euler_formula(rpy):
    # Covers all four branches of the conversion (trace > 0 and each largest diagonal term).
    R = rpy_to_rotation_matrix(rpy)
    q = rotation_matrix_to_quaternion(R)
    expected = rpy_to_quaternion(rpy)  # an independent formula, up to the sign of q
    expected = expected if expected[0] >= 0.0 else -expected
    assert q[0] >= 0.0
    np.testing.assert_allclose(abs(q @ expected), 1.0, atol=1e-12)
    np.testing.assert_allclose(quaternion_to_rotation_matrix(q), R, atol=1e-12)
    np.testing.assert_allclose(rotation_matrix_to_rpy(quaternion_to_rotation_matrix(q)),
                               rotation_matrix_to_rpy(R), atol=1e-12)


def test_rotation_matrix_to_quaternion_of_yaw_90_deg():
    q = rotation_matrix_to_quaternion([[0, -1, 0], [1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(q, [np.sqrt(0.5), 0, 0, np.sqrt(0.5)], atol=1e-15)
