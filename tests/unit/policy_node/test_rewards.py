"""Each reward term against hand-computed values; weights, dt scaling, positive clip."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from go2_common.rotations import rpy_to_quaternion
from policy_node import rewards as R
from policy_node.quaternions import quat_rotate_inverse, quat_to_rotation_vector, roll_pitch_error


def _state(**kw) -> R.RewardState:
    base = dict(
        base_quat=np.array([[1.0, 0.0, 0.0, 0.0]]), ref_roll_pitch=np.zeros((1, 2)),
        base_lin_vel=np.zeros((1, 3)), ref_lin_vel=np.zeros((1, 3)),
        base_ang_vel=np.zeros((1, 3)), ref_ang_vel=np.zeros((1, 3)),
        joint_pos=np.zeros((1, 12)), ref_joint_pos=np.zeros((1, 12)),
        action=np.zeros((1, 12)), previous_action=np.zeros((1, 12)),
        joint_vel=np.zeros((1, 12)), previous_joint_vel=np.zeros((1, 12)), dt=0.02)
    base.update({k: np.atleast_2d(np.asarray(v, dtype=float)) if k != "dt" else v for k, v in kw.items()})
    return R.RewardState(**base)


CFG = R.RewardConfig()


def test_table_weights_and_sigmas():
    w = R.RewardWeights()
    assert (w.base_rotation_tracking, w.lin_vel_tracking, w.ang_vel_tracking, w.joint_pos_tracking,
            w.action_rate, w.joint_acc) == (0.5, 1.0, 0.5, 1.0, -5e-3, -1.25e-7)
    assert (CFG.sigma_base_rotation, CFG.sigma_lin_vel, CFG.sigma_ang_vel, CFG.sigma_joint_pos) == \
        (0.02, 0.25, 0.25, 0.5)
    assert set(R.REWARD_FUNCTIONS) == {f.name for f in dataclasses.fields(R.RewardWeights)}


def test_base_rotation_tracking():
    # Roll 0.01 rad against a level reference: exp(-(0.01 / 0.02)^2) = exp(-0.25).
    q = rpy_to_quaternion([0.01, 0.0, 0.7])  # yaw is not tracked
    s = _state(base_quat=q)
    assert R.base_rotation_tracking(s, CFG)[0] == pytest.approx(math.exp(-0.25), rel=1e-9)
    # Roll 0.01 and pitch -0.02 against reference (0.01, 0): exp(-(0.02/0.02)^2) = exp(-1).
    s = _state(base_quat=rpy_to_quaternion([0.01, -0.02, -2.0]), ref_roll_pitch=[0.01, 0.0])
    assert R.base_rotation_tracking(s, CFG)[0] == pytest.approx(math.exp(-1.0), rel=1e-3)
    # Exactly on the reference: 1.
    s = _state(base_quat=rpy_to_quaternion([0.03, 0.02, 1.0]), ref_roll_pitch=[0.03, 0.02])
    assert R.base_rotation_tracking(s, CFG)[0] == pytest.approx(1.0, abs=1e-12)


def test_velocity_and_joint_tracking():
    s = _state(base_lin_vel=[0.5, 0.1, 0.0], ref_lin_vel=[0.6, 0.0, 0.05])
    # err (0.1, -0.1, 0.05) / 0.25 -> squares 0.16 + 0.16 + 0.04 = 0.36
    assert R.lin_vel_tracking(s, CFG)[0] == pytest.approx(math.exp(-0.36))
    s = _state(base_ang_vel=[0.0, 0.0, 0.5], ref_ang_vel=[0.0, 0.0, 1.0])
    assert R.ang_vel_tracking(s, CFG)[0] == pytest.approx(math.exp(-4.0))  # (0.5 / 0.25)^2
    q_ref = np.zeros(12)
    q_ref[[1, 2]] = [0.1, -0.2]
    s = _state(ref_joint_pos=q_ref)
    assert R.joint_pos_tracking(s, CFG)[0] == pytest.approx(math.exp(-(0.04 + 0.16)))  # (0.1/.5)^2+(0.2/.5)^2


def test_regularisation_terms():
    a = np.zeros(12)
    a[0], a[5] = 1.0, -2.0
    assert R.action_rate(_state(action=a), CFG)[0] == pytest.approx(5.0)
    dq = np.zeros(12)
    dq[3] = 0.2
    # ((0.2 - 0) / 0.02)^2 = 100
    assert R.joint_acc(_state(joint_vel=dq, dt=0.02), CFG)[0] == pytest.approx(100.0)


def test_total_is_weighted_dt_scaled_and_clipped_at_zero():
    s = _state(base_lin_vel=[0.25, 0.0, 0.0])  # lin vel term exp(-1); the others 1 or 0
    total, terms = R.compute_rewards(s, CFG)
    expected = 0.02 * (0.5 + math.exp(-1.0) + 0.5 + 1.0)
    assert total[0] == pytest.approx(expected)
    assert terms["lin_vel_tracking"][0] == pytest.approx(0.02 * math.exp(-1.0))
    # A large action rate makes the sum negative: clipped to 0 (legged_gym), or not.
    s = _state(action=np.full(12, 10.0), base_lin_vel=[5.0, 0, 0], ref_joint_pos=np.full(12, 3.0),
               base_ang_vel=[5.0, 0, 0], base_quat=rpy_to_quaternion([0.5, 0, 0]))
    total, terms = R.compute_rewards(s, CFG)
    assert total[0] == 0.0
    raw_total, _ = R.compute_rewards(s, dataclasses.replace(CFG, only_positive_rewards=False))
    assert raw_total[0] == pytest.approx(sum(t[0] for t in terms.values())) and raw_total[0] < 0
    unscaled, _ = R.compute_rewards(_state(), dataclasses.replace(CFG, scale_by_dt=False))
    assert unscaled[0] == pytest.approx(3.0)


def test_quaternion_helpers():
    q = rpy_to_quaternion([0.0, 0.0, math.pi / 2])[None]
    np.testing.assert_allclose(quat_rotate_inverse(q, np.array([[1.0, 0.0, 0.0]])), [[0.0, -1.0, 0.0]],
                               atol=1e-12)
    rv = quat_to_rotation_vector(rpy_to_quaternion([0.3, 0.0, 0.0])[None])
    np.testing.assert_allclose(rv, [[0.3, 0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(roll_pitch_error(rpy_to_quaternion([0.0, 0.1, 2.5])[None], np.zeros((1, 2))),
                               [[0.0, 0.1]], atol=1e-9)
