"""quaternion_to_rpy (matrix-free) equals the rotation-matrix path bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common.rotations import (quaternion_to_rotation_matrix, quaternion_to_rpy,
                                  rotation_matrix_to_rpy, rpy_to_quaternion)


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
