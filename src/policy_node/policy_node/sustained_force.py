"""Sustained horizontal forces on the base in training, and the MPC's answer to them.

The paper's push protocol holds a constant horizontal force on the CoM for seconds;
legged_gym's pushes (``max_push_vel``) are velocity kicks, so a policy trained with
them alone never feels a force that lasts.  ``SustainedForceSchedule`` draws, per env,
a force held for ``interval_s``: with probability ``probability`` a magnitude
``U(0, max_n)`` N in a uniformly drawn heading-frame direction, else none.

``static_force_compensation`` is the feed-forward that an MPC which knew the force
would add at steady state: the least-norm change of the stance feet's ground reaction
forces that cancels the force and its moment about the CoM,

    min sum_i |df_i|^2  s.t.  sum_i df_i = -F,  sum_i r_i x df_i = 0   (i: stance feet)

(``r_i``: foot relative to the base origin, world axes; where a diagonal stance pair
cannot cancel the moment about its own axis, the force is cancelled and the moment
least-squares), turned into joint torques
``dtau_i = -J_i^T R^T df_i`` like ``tau_ff``.  With it, training sees the decoupled
split the paper describes (forces from the MPC, gait from the policy) under a
sustained force.  It is a training surrogate of the online MPC, which has no
dataset entry for a pushed robot; it goes beyond the paper (see docs/training.md).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from go2_common import leg_kinematics


@dataclasses.dataclass
class SustainedForceConfig:
    """Sustained base forces in training (off by default: the paper has none)."""

    #: Largest force magnitude, N (0: off).
    max_n: float = 0.0
    #: How long one draw is held, s.
    interval_s: float = 4.0
    #: Probability that a draw is a force (else no force for that interval).
    probability: float = 0.5
    #: Add ``static_force_compensation`` to ``tau_ff`` (methods with feed-forward only).
    compensate: bool = True

    def __post_init__(self) -> None:
        if not (math.isfinite(self.max_n) and self.max_n >= 0):
            raise ValueError(f"max_n must be >= 0 N, got {self.max_n}")
        if not (math.isfinite(self.interval_s) and self.interval_s > 0):
            raise ValueError(f"interval_s must be > 0 s, got {self.interval_s}")
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"probability must be in [0, 1], got {self.probability}")

    @property
    def enabled(self) -> bool:
        return self.max_n > 0


class SustainedForceSchedule:
    """Per-env heading-frame forces (N, 2), redrawn every ``interval_s`` of each env's episode."""

    def __init__(self, config: SustainedForceConfig, num_envs: int, policy_dt: float,
                 rng: np.random.Generator) -> None:
        self.cfg = config
        self.rng = rng
        self.interval_steps = max(1, int(round(config.interval_s / policy_dt)))
        self.force_heading = np.zeros((num_envs, 2))

    def redraw(self, ids: np.ndarray) -> None:
        k = ids.size
        if k == 0:
            return
        on = self.rng.random(k) < self.cfg.probability
        magnitude = self.rng.uniform(0.0, self.cfg.max_n, size=k) * on
        angle = self.rng.uniform(-math.pi, math.pi, size=k)
        self.force_heading[ids, 0] = magnitude * np.cos(angle)
        self.force_heading[ids, 1] = magnitude * np.sin(angle)

    def update(self, episode_step: np.ndarray) -> None:
        """Redraw the envs whose episode step is a multiple of the interval (0 included)."""
        self.redraw(np.flatnonzero(episode_step % self.interval_steps == 0))

    def world_forces(self, yaw: np.ndarray) -> np.ndarray:
        """(N, 3) world-frame forces, N: the heading-frame forces rotated by each base yaw."""
        c, s = np.cos(yaw), np.sin(yaw)
        fx, fy = self.force_heading[:, 0], self.force_heading[:, 1]
        return np.stack([c * fx - s * fy, s * fx + c * fy, np.zeros_like(fx)], axis=1)


_RIDGE = 1e-9
_MOMENT_ROW_SCALE = 0.1


def _skew(r: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrices."""
    z = np.zeros(r.shape[:-1])
    return np.stack([np.stack([z, -r[..., 2], r[..., 1]], -1),
                     np.stack([r[..., 2], z, -r[..., 0]], -1),
                     np.stack([-r[..., 1], r[..., 0], z], -1)], -2)


def static_force_compensation(q: np.ndarray, rotation: np.ndarray, stance: np.ndarray,
                              force_world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint torques that cancel a force on the base with the stance feet (module docstring).

    Args:
        q: (N, 12) joint positions, rad, motor order.
        rotation: (N, 3, 3) world <- base rotations.
        stance: (N, 4) bool, the feet that may push (reference contact).
        force_world: (N, 3) external force on the base, world frame, N.

    Returns:
        ``(dtau, df)``: (N, 12) joint torques, N m, and (N, 4, 3) the added ground reaction
        forces (ground -> foot, world frame, N; zero on swing feet).  A stance set that
        cannot cancel the moment (e.g. a diagonal pair, about its own axis) gets the
        least-squares answer (a ridge of 1e-9 on the 6 x 6 Gram matrix).
    """
    n = q.shape[0]
    feet_base, jac_base = leg_kinematics.foot_positions_and_jacobians_base(q)  # (N,4,3), (N,4,3,3)
    r_world = np.einsum("nij,nlj->nli", rotation, feet_base)
    mask = stance.astype(np.float64)[:, :, None, None]                      # (N,4,1,1)
    eye = np.broadcast_to(np.eye(3), (n, 4, 3, 3))
    # The moment rows are scaled down, so that where both cannot hold (a diagonal pair and
    # a force across it) the force is cancelled first and the moment as well as it can be.
    blocks = np.concatenate([eye, _MOMENT_ROW_SCALE * _skew(r_world)], axis=2) * mask  # (N,4,6,3)
    a = blocks.transpose(0, 2, 1, 3).reshape(n, 6, 12)
    b = np.concatenate([-force_world, np.zeros((n, 3))], axis=1)            # (N,6)
    # Least-norm df = A^T (A A^T)^-1 b, with a tiny ridge on A A^T (units m^2 on the moment
    # rows) so that a rank-deficient stance set gets the least-squares answer.
    gram = a @ a.transpose(0, 2, 1) + _RIDGE * np.eye(6)
    df = (a.transpose(0, 2, 1) @ np.linalg.solve(gram, b[:, :, None]))[..., 0]   # (N,12)
    df = df.reshape(n, 4, 3) * stance[:, :, None]
    df_base = np.einsum("nji,nlj->nli", rotation, df)                       # R^T df
    dtau = -np.einsum("nlji,nlj->nli", jac_base, df_base)                   # -J^T (R^T df)
    return dtau.reshape(n, 12), df
