"""Rewards of the paper's Table "Reward Functions", one small named function each.

Each function takes the batch ``RewardState`` and the ``RewardConfig`` and
returns the unweighted term, shape (B,).  ``REWARD_FUNCTIONS`` maps each key to
its function; the key is also the name of its weight in ``RewardWeights``:

==========================  ======  ==========================================================
key                         weight  term
==========================  ======  ==========================================================
``base_rotation_tracking``  0.5     ``exp(-||e_rp / 0.02||^2)``, ``e_rp`` the roll/pitch part of
                                    the quaternion difference ``q_ref^-1 q`` (rotation vector)
``lin_vel_tracking``        1       ``exp(-||(v_ref - v) / 0.25||^2)``, base velocity, body frame
``ang_vel_tracking``        0.5     ``exp(-||(w_ref - w) / 0.25||^2)``, angular velocity, body
``joint_pos_tracking``      1       ``exp(-||(q_ref - q) / 0.5||^2)``, 12 joints
``action_rate``             -5e-3   ``||r_t - r_{t-1}||^2`` (raw actions)
``joint_acc``               -1.25e-7 ``||(dq_t - dq_{t-1}) / dt||^2`` (dt = policy step)
==========================  ======  ==========================================================

The reference orientation has the reference roll and pitch and the robot's own
yaw (the heading is not tracked: the dataset's yaw is the integral of the
commanded turn rate from 0).  Velocities are tracked in all three axes, as the
MPC reference gives them (the paper: "tracking of the reference base twist").

As in legged_gym, the total reward of a step is ``sum_k weight_k * dt * term_k``
(``scale_by_dt``; the paper's weights are legged_gym-style, before the dt
scaling) and, with ``only_positive_rewards`` (legged_gym's default), clipped at 0.
"""

from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from policy_node.quaternions import roll_pitch_error


@dataclasses.dataclass
class RewardWeights:
    """Weight of each reward term (the paper's table); field names = ``REWARD_FUNCTIONS`` keys."""

    base_rotation_tracking: float = 0.5
    lin_vel_tracking: float = 1.0
    ang_vel_tracking: float = 0.5
    joint_pos_tracking: float = 1.0
    action_rate: float = -5e-3
    joint_acc: float = -1.25e-7


@dataclasses.dataclass
class RewardConfig:
    weights: RewardWeights = dataclasses.field(default_factory=RewardWeights)
    #: sigma of each tracking term (rad, m/s, rad/s, rad).
    sigma_base_rotation: float = 0.02
    sigma_lin_vel: float = 0.25
    sigma_ang_vel: float = 0.25
    sigma_joint_pos: float = 0.5
    #: Multiply every weight by the policy step dt (legged_gym).
    scale_by_dt: bool = True
    #: Clip the total reward of a step at 0 (legged_gym's ``only_positive_rewards``).
    only_positive_rewards: bool = True

    def __post_init__(self) -> None:
        for name in ("sigma_base_rotation", "sigma_lin_vel", "sigma_ang_vel", "sigma_joint_pos"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0")


@dataclasses.dataclass
class RewardState:
    """Everything the rewards read, batched (B robots); frames and units as in the rewards table."""

    base_quat: np.ndarray  #: (B, 4) w, x, y, z, world <- base
    ref_roll_pitch: np.ndarray  #: (B, 2) rad
    base_lin_vel: np.ndarray  #: (B, 3) body frame, m/s
    ref_lin_vel: np.ndarray  #: (B, 3) body frame, m/s
    base_ang_vel: np.ndarray  #: (B, 3) body frame, rad/s
    ref_ang_vel: np.ndarray  #: (B, 3) body frame, rad/s
    joint_pos: np.ndarray  #: (B, 12) rad
    ref_joint_pos: np.ndarray  #: (B, 12) rad
    action: np.ndarray  #: (B, 12) raw action of this step
    previous_action: np.ndarray  #: (B, 12) raw action of the previous step
    joint_vel: np.ndarray  #: (B, 12) rad/s after this step
    previous_joint_vel: np.ndarray  #: (B, 12) rad/s before this step
    dt: float  #: policy step, s


# ----------------------------------------------------------------------------- terms


def _tracking(err: np.ndarray, sigma: float) -> np.ndarray:
    return np.exp(-np.sum(np.square(err / sigma), axis=1))


def base_rotation_tracking(s: RewardState, cfg: RewardConfig) -> np.ndarray:
    return _tracking(roll_pitch_error(s.base_quat, s.ref_roll_pitch), cfg.sigma_base_rotation)


def lin_vel_tracking(s: RewardState, cfg: RewardConfig) -> np.ndarray:
    return _tracking(s.ref_lin_vel - s.base_lin_vel, cfg.sigma_lin_vel)


def ang_vel_tracking(s: RewardState, cfg: RewardConfig) -> np.ndarray:
    return _tracking(s.ref_ang_vel - s.base_ang_vel, cfg.sigma_ang_vel)


def joint_pos_tracking(s: RewardState, cfg: RewardConfig) -> np.ndarray:
    return _tracking(s.ref_joint_pos - s.joint_pos, cfg.sigma_joint_pos)


def action_rate(s: RewardState, cfg: RewardConfig) -> np.ndarray:
    return np.sum(np.square(s.action - s.previous_action), axis=1)


def joint_acc(s: RewardState, cfg: RewardConfig) -> np.ndarray:
    return np.sum(np.square((s.joint_vel - s.previous_joint_vel) / s.dt), axis=1)


#: key -> term; every key is a field of ``RewardWeights``.
REWARD_FUNCTIONS: dict[str, Callable[[RewardState, RewardConfig], np.ndarray]] = {
    "base_rotation_tracking": base_rotation_tracking,
    "lin_vel_tracking": lin_vel_tracking,
    "ang_vel_tracking": ang_vel_tracking,
    "joint_pos_tracking": joint_pos_tracking,
    "action_rate": action_rate,
    "joint_acc": joint_acc,
}
assert set(REWARD_FUNCTIONS) == {f.name for f in dataclasses.fields(RewardWeights)}


def compute_rewards(s: RewardState, cfg: RewardConfig) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(total (B,), {key: weighted term (B,)}) of one step (see the module docstring)."""
    scale = s.dt if cfg.scale_by_dt else 1.0
    terms: dict[str, np.ndarray] = {}
    total = np.zeros(np.asarray(s.joint_pos).shape[0])
    for key, fn in REWARD_FUNCTIONS.items():
        weight = getattr(cfg.weights, key)
        if weight == 0.0:
            continue
        term = weight * scale * fn(s, cfg)
        terms[key] = term
        total += term
    if cfg.only_positive_rewards:
        np.maximum(total, 0.0, out=total)
    return total, terms
