"""The compiled leg kinematics (go2_common.leg_kernel) against the NumPy module and pinocchio.

``leg_kinematics`` is checked on its own (by hand, against chained transforms, its
Jacobian against finite differences) and ``kinematics`` (pinocchio) against MuJoCo;
the kernels must give their numbers."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common import leg_kernel
from go2_common import leg_kinematics as lk
from go2_common.constants import DEFAULT_JOINT_POSITIONS
from go2_common.rotations import rotation_matrix_to_quaternion, rpy_to_rotation_matrix

pytestmark = pytest.mark.skipif(not leg_kernel.AVAILABLE, reason="numba is not installed")


def _draws(n=200, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (DEFAULT_JOINT_POSITIONS + rng.normal(0.0, 0.5, 12), rng.normal(0.0, 5.0, 12),
               rpy_to_rotation_matrix(rng.normal(0.0, 0.4, 3)), rng.normal(0.0, 1.0, 3), rng.normal(0.0, 60.0, (4, 3)))


def test_feet_jacobians_and_velocities_are_the_numpy_module_s():
    for q, dq, _, _, _ in _draws():
        p, J = leg_kernel.feet_and_jacobians(q)
        p_ref, J_ref = lk.foot_positions_and_jacobians_base(q)
        np.testing.assert_allclose(p, p_ref, rtol=0, atol=1e-15)
        np.testing.assert_allclose(J, J_ref, rtol=0, atol=1e-15)
        p2, v = leg_kernel.feet_and_velocities(q, dq)
        np.testing.assert_array_equal(p2, p)
        np.testing.assert_allclose(v, lk.foot_velocities_base(q, dq), rtol=0, atol=1e-13)


def test_world_feet_and_torques_are_pinocchio_s():
    from go2_common.kinematics import Go2Model

    model = Go2Model()
    for q, _, R, position, grf in _draws(50, seed=1):
        fk = model.foot_kinematics(position, rotation_matrix_to_quaternion(R), q)
        p, J = leg_kernel.feet_and_jacobians(q)
        np.testing.assert_allclose(leg_kernel.feet_world(p, position, R), fk.positions_world, rtol=0, atol=1e-12)
        np.testing.assert_allclose(J, fk.leg_jacobians_base, rtol=0, atol=1e-12)
        np.testing.assert_allclose(leg_kernel.torques(J, R, grf), np.asarray(fk.feedforward_torques(grf)),
                                   rtol=0, atol=1e-10)
