"""Foothold planning (Raibert heuristic) and swing-foot trajectories.

All positions are foot-sphere centres in the world frame (``odom``), metres;
the foot contact point is ``FOOT_RADIUS`` below.  Leg order FR, FL, RR, RL.

Foothold of a swing leg, evaluated for its touchdown time ``t_td = t + t_left``::

    p_hip(t_td) = p_base + v_cmd_world t_left + Rz(yaw + wz t_left) p_nom_xy
    p           = p_hip(t_td) + v T_stance / 2 + k (v - v_cmd_world)
                  + 0.5 (h / g) (v x omega_cmd)                  (xy only)

with ``p_nom_xy`` the leg's nominal foot point in the base frame (hip joint
position shifted laterally by ``foot_lateral_offset``), ``v`` the measured base
velocity (world), ``omega_cmd = (0, 0, wz)``, ``h`` the desired height; the
offset from ``p_hip(t_td)`` is clamped to ``+-max_foothold_offset`` per axis.
The touchdown height is the lift-off height (flat-ground assumption).

Swing trajectory from lift-off ``p0`` to foothold ``p1`` over the swing duration
``T_sw`` with swing fraction ``s in [0, 1]``: xy follow the cubic Bezier curve
with control points ``(p0, p0, p1, p1)``, i.e. ``p0 + (p1 - p0)(3 s^2 - 2 s^3)``
(zero velocity at both ends); z rises with the same profile from ``z0`` to
``z_apex = max(z0, z1) + apex`` over the first half of the swing and descends
to ``z1`` over the second half.
"""

from __future__ import annotations

import math

import numpy as np

from go2_common.constants import HIP_POSITIONS_BASE, LEG_SIDE_SIGN, NUM_LEGS

from .config import FootholdConfig


def nominal_foot_xy(lateral_offset: float) -> np.ndarray:
    """(4, 2) nominal foot points in the base frame: hip joint + lateral offset."""
    xy = HIP_POSITIONS_BASE[:, :2].copy()
    xy[:, 1] += LEG_SIDE_SIGN * lateral_offset
    return xy


def raibert_foothold(
    p_hip_td: np.ndarray,
    v_world: np.ndarray,
    v_cmd_world: np.ndarray,
    wz_cmd: float,
    stance_time: float,
    velocity_gain: float,
    height: float,
    gravity: float,
    centrifugal: bool = True,
    max_offset: float | None = None,
) -> np.ndarray:
    """Raibert foothold xy (see the module docstring).

    Args:
        p_hip_td: (..., 2 or 3) hip (nominal foot point) at touchdown, world.
        v_world: (2 or 3,) measured base velocity, world.
        v_cmd_world: (2 or 3,) commanded velocity, world.
        wz_cmd: commanded yaw rate, rad/s.
        stance_time, velocity_gain, height, gravity: see ``FootholdConfig``.
        max_offset: clamp of each xy offset component, m (None: no clamp).

    Returns:
        (..., 2) foothold xy, world.
    """
    vx, vy = float(v_world[0]), float(v_world[1])
    cx, cy = float(v_cmd_world[0]), float(v_cmd_world[1])
    off = np.array(
        [
            0.5 * stance_time * vx + velocity_gain * (vx - cx),
            0.5 * stance_time * vy + velocity_gain * (vy - cy),
        ]
    )
    if centrifugal:
        # v x omega with omega = (0, 0, wz): (vy wz, -vx wz, 0).
        c = 0.5 * height / gravity
        off += c * np.array([vy * wz_cmd, -vx * wz_cmd])
    if max_offset is not None:
        off = np.clip(off, -max_offset, max_offset)
    return np.asarray(p_hip_td)[..., :2] + off


def swing_trajectory(
    p0: np.ndarray, p1: np.ndarray, s: np.ndarray, swing_time: float, apex_height: float
) -> tuple[np.ndarray, np.ndarray]:
    """Swing-foot position and velocity (see the module docstring).

    Args:
        p0, p1: (..., 3) lift-off and touchdown positions, world.
        s: (...,) swing fraction in [0, 1].
        swing_time: swing duration, s.
        apex_height: apex above ``max(z0, z1)``, m.

    Returns:
        ``(pos, vel)``, each (..., 3), world, m and m/s.
    """
    p0 = np.asarray(p0, dtype=float)
    p1 = np.asarray(p1, dtype=float)
    s = np.asarray(s, dtype=float)
    if p0.shape == p1.shape and p0.shape[:-1] == s.shape and p0.ndim == 2:
        shape = p0.shape  # fast path: (n, 3), (n,)
        a, b, ss = p0.tolist(), p1.tolist(), s.tolist()
    else:
        shape = np.broadcast_shapes(p0.shape, p1.shape, s.shape + (3,))
        a = np.broadcast_to(p0, shape).reshape(-1, 3).tolist()
        b = np.broadcast_to(p1, shape).reshape(-1, 3).tolist()
        ss = np.broadcast_to(s, shape[:-1]).reshape(-1).tolist()
    inv_T = 1.0 / swing_time
    pos = []
    vel = []
    # A Python loop: a handful of feet, where numpy's per-call overhead dominates.
    for (x0, y0, z0), (x1, y1, z1), si in zip(a, b, ss):
        si = 0.0 if si < 0.0 else (1.0 if si > 1.0 else si)
        bz = si * si * (3.0 - 2.0 * si)  # Bezier (p0, p0, p1, p1) progress
        dbz = 6.0 * si * (1.0 - si) * inv_T
        dx, dy = x1 - x0, y1 - y0
        z_apex = (z0 if z0 > z1 else z1) + apex_height
        if si < 0.5:
            u, za, zb = 2.0 * si, z0, z_apex
        else:
            u, za, zb = 2.0 * si - 1.0, z_apex, z1
        bu = u * u * (3.0 - 2.0 * u)
        dbu = 12.0 * u * (1.0 - u) * inv_T
        pos.append((x0 + dx * bz, y0 + dy * bz, za + (zb - za) * bu))
        vel.append((dx * dbz, dy * dbz, (zb - za) * dbu))
    return np.array(pos).reshape(shape), np.array(vel).reshape(shape)


class FootholdPlanner:
    """Footholds for the legs that are in swing now (vectorised over legs)."""

    def __init__(self, cfg: FootholdConfig, stance_time: float, height: float, gravity: float):
        self.cfg = cfg
        self.stance_time = float(stance_time)
        self.height = float(height)
        self.gravity = float(gravity)
        self.nominal_xy = nominal_foot_xy(cfg.foot_lateral_offset)

    def hip_at_touchdown(
        self, p_base: np.ndarray, yaw: float, v_cmd_world: np.ndarray, wz_cmd: float, t_left: np.ndarray
    ) -> np.ndarray:
        """(4, 2) nominal foot points at ``t + t_left`` with the base moving at the command."""
        yaw_td = yaw + wz_cmd * t_left
        c, s = np.cos(yaw_td), np.sin(yaw_td)
        nx, ny = self.nominal_xy[:, 0], self.nominal_xy[:, 1]
        out = np.empty((t_left.shape[0], 2))
        out[:, 0] = p_base[0] + v_cmd_world[0] * t_left + c * nx - s * ny
        out[:, 1] = p_base[1] + v_cmd_world[1] * t_left + s * nx + c * ny
        return out

    def footholds(
        self,
        p_base: np.ndarray,
        yaw: float,
        v_world: np.ndarray,
        v_cmd_world: np.ndarray,
        wz_cmd: float,
        t_left: np.ndarray,
        touchdown_z: np.ndarray,
    ) -> np.ndarray:
        """(4, 3) footholds for all legs (meaningful for the swing legs).

        Args:
            p_base: (3,) base position, world.
            yaw: base yaw, rad.
            v_world: (3,) measured base velocity, world.
            v_cmd_world: (3,) commanded velocity, world.
            wz_cmd: commanded yaw rate.
            t_left: (4,) time to touchdown, s.
            touchdown_z: (4,) touchdown heights (foot centre), world.
        """
        cfg = self.cfg
        vx, vy = float(v_world[0]), float(v_world[1])
        cx, cy = float(v_cmd_world[0]), float(v_cmd_world[1])
        k = cfg.velocity_gain
        ox = 0.5 * self.stance_time * vx + k * (vx - cx)
        oy = 0.5 * self.stance_time * vy + k * (vy - cy)
        if cfg.centrifugal_term:
            c = 0.5 * self.height / self.gravity
            ox += c * vy * wz_cmd
            oy -= c * vx * wz_cmd
        m = cfg.max_foothold_offset
        ox = -m if ox < -m else (m if ox > m else ox)
        oy = -m if oy < -m else (m if oy > m else oy)
        px, py = float(p_base[0]), float(p_base[1])
        out = np.empty((NUM_LEGS, 3))
        for i, (tl, (nx, ny), z) in enumerate(zip(t_left.tolist(), self.nominal_xy.tolist(), touchdown_z.tolist())):
            yaw_td = yaw + wz_cmd * tl
            c_, s_ = math.cos(yaw_td), math.sin(yaw_td)
            out[i, 0] = px + cx * tl + c_ * nx - s_ * ny + ox
            out[i, 1] = py + cy * tl + s_ * nx + c_ * ny + oy
            out[i, 2] = z
        return out
