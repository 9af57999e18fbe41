"""Sustained base forces in training and their static compensation (hand-checkable physics)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from go2_common import constants as C
from go2_common import leg_kinematics
from policy_node.quaternions import quat_from_rpy, quat_to_rotation_matrix
from policy_node.sustained_force import (SustainedForceConfig, SustainedForceSchedule,
                                         static_force_compensation)


def _pose(n, rpy=(0.0, 0.0, 0.0), seed=0):
    rng = np.random.default_rng(seed)
    q = C.DEFAULT_JOINT_POSITIONS + rng.uniform(-0.2, 0.2, size=(n, 12))
    quat = quat_from_rpy(np.full(n, rpy[0]), np.full(n, rpy[1]), np.full(n, rpy[2]))
    return q, quat_to_rotation_matrix(quat)


def test_four_stance_feet_cancel_the_force_and_its_moment():
    q, rot = _pose(6, rpy=(0.05, -0.1, 0.7))
    force = np.array([[-60.0, 0, 0], [0, 40, 0], [30, -30, 0], [80, 0, 0], [0, 0, 0], [-10, 25, 0]])
    stance = np.ones((6, 4), bool)
    dtau, df = static_force_compensation(q, rot, stance, force)
    np.testing.assert_allclose(df.sum(axis=1), -force, atol=1e-6)
    feet_world = np.einsum("nij,nlj->nli", rot, leg_kinematics.foot_positions_base(q))
    np.testing.assert_allclose(np.cross(feet_world, df).sum(axis=1), 0.0, atol=1e-4)
    np.testing.assert_allclose(dtau[4], 0.0, atol=1e-9)  # no force, no torque


def test_only_stance_feet_push_and_a_diagonal_pair_still_cancels_the_force():
    q, rot = _pose(4)
    stance = np.zeros((4, 4), bool)
    stance[:, [0, 3]] = True  # FR + RL, a trot's diagonal
    force = np.array([[-50.0, 0, 0], [0, 50, 0], [35, 35, 0], [-20, 45, 0]])
    dtau, df = static_force_compensation(q, rot, stance, force)
    assert np.all(df[:, [1, 2]] == 0.0) and np.all(dtau.reshape(4, 4, 3)[:, [1, 2]] == 0.0)
    np.testing.assert_allclose(df.sum(axis=1), -force, atol=0.2)  # the moment gives way first


def test_the_torques_are_minus_j_transpose_of_the_forces_by_finite_differences():
    """Virtual work: dtau . dq = -(R^T df) . d(foot position), with the foot's motion
    from finite differences of the forward kinematics (not the module's Jacobian)."""
    q, rot = _pose(3, rpy=(0.0, 0.1, -1.2), seed=4)
    stance = np.array([[1, 1, 1, 1], [1, 0, 0, 1], [0, 1, 1, 0]], bool)
    force = np.array([[-45.0, 20.0, 0.0], [30.0, 0.0, 0.0], [0.0, -40.0, 0.0]])
    dtau, df = static_force_compensation(q, rot, stance, force)
    df_base = np.einsum("nji,nlj->nli", rot, df)
    eps = 1e-6
    for j in range(12):
        dq = np.zeros(12)
        dq[j] = eps
        dp = (leg_kinematics.foot_positions_base(q + dq) - leg_kinematics.foot_positions_base(q - dq)) / (2 * eps)
        work = -np.einsum("nlk,nlk->n", df_base, dp)
        np.testing.assert_allclose(dtau[:, j], work, rtol=1e-6, atol=1e-6)


def test_the_schedule_draws_heading_frame_forces_and_holds_them():
    cfg = SustainedForceConfig(max_n=80.0, interval_s=2.0, probability=0.5)
    sched = SustainedForceSchedule(cfg, 4000, 0.02, np.random.default_rng(1))
    sched.update(np.zeros(4000, dtype=np.int64))
    mag = np.linalg.norm(sched.force_heading, axis=1)
    assert mag.max() <= 80.0 and 0.45 < np.mean(mag > 0) < 0.55
    held = sched.force_heading.copy()
    sched.update(np.full(4000, 37))          # not a multiple of 100 steps: held
    np.testing.assert_array_equal(sched.force_heading, held)
    sched.update(np.full(4000, 100))         # 2 s later: redrawn
    assert not np.array_equal(sched.force_heading, held)
    yaw = np.full(4000, math.pi / 2)         # heading +y: a forward force points along world +y
    world = sched.world_forces(yaw)
    np.testing.assert_allclose(world[:, 1], sched.force_heading[:, 0], atol=1e-9)
    np.testing.assert_allclose(world[:, 0], -sched.force_heading[:, 1], atol=1e-9)
    assert np.all(world[:, 2] == 0.0)


@pytest.mark.parametrize("bad", [dict(max_n=-1.0), dict(max_n=math.nan), dict(interval_s=0.0),
                                 dict(probability=1.5)])
def test_config_rejects_bad_values(bad):
    with pytest.raises(ValueError):
        SustainedForceConfig(**bad)
    assert not SustainedForceConfig().enabled and SustainedForceConfig(max_n=1.0).enabled
