"""Policy output -> target joint positions ``a``: one mapping shared by training and the node.

The network outputs a raw action ``r`` (12, motor order).  As in legged_gym::

    r_clipped = clip(r, -clip_actions, clip_actions)          (clip_actions 100)
    a         = clip(q_default + action_scale * r_clipped,     (action_scale 0.25)
                     JOINT_LOWER_LIMITS, JOINT_UPPER_LIMITS)

``a`` (rad) is what ``/policy/action`` carries and what the LLC tracks with
``Kp (a - q) - Kd dq (+ tau_ff)``.  The final clip to the joint range is the
LLC's own (``llc.clip_to_limits``), applied here too so that training sees the
targets the robot gets.  The clipped raw action is the ``previous_action`` of
the next observation (legged_gym's ``self.actions``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from go2_common import constants as C


@dataclasses.dataclass
class ActionConfig:
    """Action mapping parameters; stored with every exported policy."""

    action_scale: float = 0.25
    clip_actions: float = 100.0

    def __post_init__(self) -> None:
        if not self.action_scale > 0 or not self.clip_actions > 0:
            raise ValueError("action_scale and clip_actions must be > 0")


def clip_raw_action(raw: np.ndarray, config: ActionConfig | None = None) -> np.ndarray:
    """``clip(raw, -clip_actions, clip_actions)`` (any shape (..., 12))."""
    cfg = config or ActionConfig()
    return np.clip(raw, -cfg.clip_actions, cfg.clip_actions)


def action_to_joint_targets(raw: np.ndarray, config: ActionConfig | None = None) -> np.ndarray:
    """Target joint positions ``a`` (..., 12), rad, of raw policy outputs (..., 12)."""
    cfg = config or ActionConfig()
    target = C.DEFAULT_JOINT_POSITIONS + cfg.action_scale * clip_raw_action(raw, cfg)
    return np.clip(target, C.JOINT_LOWER_LIMITS, C.JOINT_UPPER_LIMITS)


def default_joint_targets() -> np.ndarray:
    """The targets of a zero raw action: the default standing pose (12,)."""
    return C.DEFAULT_JOINT_POSITIONS.copy()
