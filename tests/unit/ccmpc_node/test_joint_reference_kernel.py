"""The compiled joint references (ccmpc_node.joint_reference_kernel) against the NumPy form.

The NumPy form (``CcmpcController._joint_references_numpy``: leg IK, batched Jacobian
solve, limit clips) is checked on its own elsewhere (IK against forward kinematics,
Jacobians against finite differences); here the kernel must give its numbers to
1e-12 in the cases it covers, and say so where it does not (out of the workspace,
singular leg)."""

from __future__ import annotations

import numpy as np
import pytest

from ccmpc_node import joint_reference_kernel as jk
from ccmpc_node.config import CcmpcConfig
from ccmpc_node.controller import CcmpcController
from go2_common import leg_kinematics as lk
from go2_common.constants import DEFAULT_JOINT_POSITIONS
from go2_common.rotations import rpy_to_rotation_matrix

pytestmark = pytest.mark.skipif(not jk.AVAILABLE, reason="numba is not installed")


@pytest.fixture(scope="module")
def controller():
    return CcmpcController.from_model(CcmpcConfig())


def _case(rng, scale=1.0):
    """A walking-like state: base near 0.3 m, feet from joint angles near the default pose."""
    R = rpy_to_rotation_matrix(scale * rng.normal(0.0, [0.1, 0.1, 1.0]))
    p = np.array([0.3, -0.2, 0.3]) + scale * rng.normal(0.0, 0.02, 3)
    q_feet = DEFAULT_JOINT_POSITIONS + scale * rng.normal(0.0, 0.2, 12)
    feet_base = lk.foot_positions_base(q_feet)  # (4, 3), base frame
    foot_ref = p + feet_base @ R.T
    q_meas = DEFAULT_JOINT_POSITIONS + scale * rng.normal(0.0, 0.2, 12)
    J = lk.foot_jacobians_base(q_meas)  # (4, 3, 3)
    return dict(p=p, v=rng.normal(0.0, 0.3, 3), R=R, w=rng.normal(0.0, 0.5, 3), foot_ref=foot_ref,
                foot_vel=rng.normal(0.0, 0.5, (4, 3)), J_meas=J, p_ik=p, R_ik=R)


def test_the_kernel_gives_the_numpy_references(controller):
    rng = np.random.default_rng(11)
    kernel = jk.JointReferenceKernel()
    covered = 0
    for _ in range(300):
        case = _case(rng)
        fast = kernel(case["foot_ref"], case["foot_vel"], case["p"], case["v"], case["R"], case["w"],
                      case["J_meas"], case["p_ik"], case["R_ik"])
        if fast is None:
            continue
        covered += 1
        q_ref, dq_ref = controller._joint_references_numpy(**case)
        np.testing.assert_allclose(fast[0], q_ref, rtol=0, atol=1e-12)
        np.testing.assert_allclose(fast[1], dq_ref, rtol=1e-12, atol=1e-10)
    assert covered >= 290  # reachable feet and regular legs: the kernel's case


def test_a_foot_out_of_reach_and_a_singular_leg_fall_back_to_numpy(controller):
    rng = np.random.default_rng(5)
    case = _case(rng, scale=0.0)
    kernel = jk.JointReferenceKernel()
    args = lambda c: (c["foot_ref"], c["foot_vel"], c["p"], c["v"], c["R"], c["w"], c["J_meas"],  # noqa: E731
                      c["p_ik"], c["R_ik"])
    assert kernel(*args(case)) is not None
    far = dict(case, foot_ref=case["foot_ref"] + np.array([0.0, 0.0, -0.5]))  # 0.5 m below reach
    assert kernel(*args(far)) is None
    singular = dict(case, J_meas=np.zeros((4, 3, 3)))
    assert kernel(*args(singular)) is None
    # The controller then gives the NumPy path's answer (clamped IK / damped least squares).
    for bad in (far, singular):
        np.testing.assert_array_equal(controller._joint_references(**bad)[0],
                                      controller._joint_references_numpy(**bad)[0])


def test_the_compiled_kinematics_give_the_pinocchio_controller_s_outputs():
    """The default (compiled analytic legs) and pinocchio's kinematics: the same cycles."""
    from ccmpc_node.rollout import SrbdRollout

    outputs = []
    for pinocchio in (False, True):
        ctrl = CcmpcController.from_model(CcmpcConfig(), pinocchio_kinematics=pinocchio)
        rollout = SrbdRollout(ctrl, np.array([0.5, 0.1, 0.2]))
        outputs.append(rollout.run(200, 0.002))
    for fast, ref in zip(*outputs):
        np.testing.assert_allclose(fast.tau_ff, ref.tau_ff, rtol=0, atol=1e-8)
        np.testing.assert_allclose(fast.grf_world, ref.grf_world, rtol=0, atol=1e-8)
        np.testing.assert_allclose(fast.q_ref, ref.q_ref, rtol=0, atol=1e-10)
