"""Raw policy output -> target joint positions (shared by training and the node)."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common import constants as C
from policy_node.action import ActionConfig, action_to_joint_targets, clip_raw_action, default_joint_targets


def test_zero_action_is_the_default_pose():
    np.testing.assert_array_equal(action_to_joint_targets(np.zeros(12)), C.DEFAULT_JOINT_POSITIONS)
    np.testing.assert_array_equal(default_joint_targets(), C.DEFAULT_JOINT_POSITIONS)


def test_scale_0_25_around_the_default_pose():
    raw = np.linspace(-1.0, 1.0, 12)
    np.testing.assert_allclose(action_to_joint_targets(raw), C.DEFAULT_JOINT_POSITIONS + 0.25 * raw)
    cfg = ActionConfig(action_scale=0.5)
    np.testing.assert_allclose(action_to_joint_targets(raw, cfg), C.DEFAULT_JOINT_POSITIONS + 0.5 * raw)


def test_clipping_raw_and_to_the_joint_range():
    raw = np.full(12, 1000.0)
    np.testing.assert_array_equal(clip_raw_action(raw), np.full(12, 100.0))
    np.testing.assert_array_equal(action_to_joint_targets(raw), C.JOINT_UPPER_LIMITS)
    np.testing.assert_array_equal(action_to_joint_targets(-raw), C.JOINT_LOWER_LIMITS)
    # Batched: each row on its own.
    batch = np.stack([np.zeros(12), np.full(12, 0.4)])
    out = action_to_joint_targets(batch)
    np.testing.assert_allclose(out[1], np.clip(C.DEFAULT_JOINT_POSITIONS + 0.1, C.JOINT_LOWER_LIMITS,
                                               C.JOINT_UPPER_LIMITS))


def test_bad_config():
    with pytest.raises(ValueError):
        ActionConfig(action_scale=0.0)
