"""The Go2's leg kinematics per control tick as compiled loops (numba).

``go2_common.leg_kinematics`` (NumPy, batched, every case) is the reference and the
home of the geometry; ``tests/unit/go2_common/test_leg_kernel.py`` checks these
kernels against it to 1e-13, and ``go2_common.kinematics`` (pinocchio) agrees with
both to ~1e-15 (``test_kinematics.py``).  What they save is call overhead: a tick's
feet, Jacobians and foot velocities are ~30 NumPy calls on arrays of 4 x 3 (0.1-0.2 ms
on the development VM, in the MPC and in the estimator each), a few microseconds
compiled.

All functions take motor-order joint arrays (12,) and write into caller-owned
buffers; legs FR, FL, RR, RL; base frame unless stated.  numba compiles at the first
call and caches the machine code next to this file (``cache=True``); ``warm_up``
does that before the first control tick.
"""

from __future__ import annotations

import math

import numpy as np

from go2_common import leg_kinematics as lk
from go2_common.constants import HIP_POSITIONS_BASE, LEG_SIDE_SIGN, NUM_LEGS

try:
    import numba
except ImportError:  # pragma: no cover - numba is pinned in requirements/base.lock
    numba = None

AVAILABLE = numba is not None

#: (hip offset l1, thigh l2, calf l3), m: from ``leg_kinematics``.
LENGTHS = np.array([lk._L1, lk._L2, lk._L3])
#: Hip joint positions (4, 3) in the base frame, m, and the legs' side signs (4,), as the
#: kernels take them (contiguous float64; ``constants`` is their home).
HIP = np.ascontiguousarray(HIP_POSITIONS_BASE, dtype=float).reshape(NUM_LEGS, 3)
SIDE = np.ascontiguousarray(LEG_SIDE_SIGN, dtype=float)


def _feet_and_jacobians(q, hip, side, lengths, p_out, J_out):
    """Foot centres ``p_out`` (4, 3) and leg Jacobians ``J_out`` (4, 3, 3) (d p / d q_leg)."""
    l1, l2, l3 = lengths[0], lengths[1], lengths[2]
    for leg in range(4):
        q1, q2, q3 = q[3 * leg], q[3 * leg + 1], q[3 * leg + 2]
        c1, s1 = math.cos(q1), math.sin(q1)
        s23, c23 = math.sin(q2 + q3), math.cos(q2 + q3)
        a = l2 * math.sin(q2) + l3 * s23
        b = l2 * math.cos(q2) + l3 * c23
        y0 = side[leg] * l1
        p_out[leg, 0] = hip[leg, 0] - a
        p_out[leg, 1] = hip[leg, 1] + y0 * c1 + b * s1
        p_out[leg, 2] = hip[leg, 2] + y0 * s1 - b * c1
        J_out[leg, 0, 0] = 0.0
        J_out[leg, 0, 1] = -b
        J_out[leg, 0, 2] = -l3 * c23
        J_out[leg, 1, 0] = b * c1 - y0 * s1
        J_out[leg, 1, 1] = -a * s1
        J_out[leg, 1, 2] = -l3 * s23 * s1
        J_out[leg, 2, 0] = y0 * c1 + b * s1
        J_out[leg, 2, 1] = a * c1
        J_out[leg, 2, 2] = l3 * s23 * c1


def _feet_velocities(J, dq, v_out):
    """``v_out`` (4, 3) = J dq per leg (foot velocities relative to the base, base frame)."""
    for leg in range(4):
        for r in range(3):
            v_out[leg, r] = (J[leg, r, 0] * dq[3 * leg] + J[leg, r, 1] * dq[3 * leg + 1]
                             + J[leg, r, 2] * dq[3 * leg + 2])


def _feet_world(p_base, position, R, out):
    """``out`` (4, 3) = position + R p_base per foot (world frame)."""
    for leg in range(4):
        for r in range(3):
            out[leg, r] = position[r] + R[r, 0] * p_base[leg, 0] + R[r, 1] * p_base[leg, 1] + R[r, 2] * p_base[leg, 2]


def _torques(J, R, grf, out):
    """``out`` (12,) = -J_leg^T R^T f per leg: joint torques that make the feet push with
    ``grf`` (4, 3, world frame, ground on foot) -- the reaction on the ground is -f."""
    for leg in range(4):
        f0 = R[0, 0] * grf[leg, 0] + R[1, 0] * grf[leg, 1] + R[2, 0] * grf[leg, 2]
        f1 = R[0, 1] * grf[leg, 0] + R[1, 1] * grf[leg, 1] + R[2, 1] * grf[leg, 2]
        f2 = R[0, 2] * grf[leg, 0] + R[1, 2] * grf[leg, 1] + R[2, 2] * grf[leg, 2]
        for c in range(3):
            out[3 * leg + c] = -(J[leg, 0, c] * f0 + J[leg, 1, c] * f1 + J[leg, 2, c] * f2)


if AVAILABLE:
    _feet_and_jacobians = numba.njit(cache=True)(_feet_and_jacobians)
    _feet_velocities = numba.njit(cache=True)(_feet_velocities)
    _feet_world = numba.njit(cache=True)(_feet_world)
    _torques = numba.njit(cache=True)(_torques)


def feet_and_jacobians(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fresh ``(p (4, 3), J (4, 3, 3))`` of ``q`` (12,): ``leg_kinematics.foot_positions_and_jacobians_base``."""
    p, J = np.empty((NUM_LEGS, 3)), np.empty((NUM_LEGS, 3, 3))
    _feet_and_jacobians(np.ascontiguousarray(q, dtype=float), HIP, SIDE, LENGTHS, p, J)
    return p, J


def feet_and_velocities(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fresh ``(p (4, 3), J dq (4, 3))``: ``foot_positions_base(q), foot_velocities_base(q, dq)``."""
    p, J = feet_and_jacobians(q)
    v = np.empty((NUM_LEGS, 3))
    _feet_velocities(J, np.ascontiguousarray(dq, dtype=float), v)
    return p, v


def feet_world(p_base: np.ndarray, position: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Fresh (4, 3) world foot positions from base-frame ones, the base ``position`` (3,)
    and orientation ``R`` (3, 3, world <- base)."""
    out = np.empty((NUM_LEGS, 3))
    _feet_world(p_base, np.ascontiguousarray(position, dtype=float), np.ascontiguousarray(R, dtype=float), out)
    return out


def torques(J: np.ndarray, R: np.ndarray, grf_world: np.ndarray) -> np.ndarray:
    """Fresh (12,) ``-J^T R^T f`` per leg (``go2_common.kinematics``' ``feedforward_torques``)."""
    out = np.empty(3 * NUM_LEGS)
    _torques(J, np.ascontiguousarray(R, dtype=float), np.ascontiguousarray(grf_world, dtype=float), out)
    return out


def warm_up() -> None:
    """Compile (or load from the cache) every kernel now, not in the first control tick."""
    q = np.zeros(3 * NUM_LEGS)
    p, J = feet_and_jacobians(q)
    feet_and_velocities(q, q)
    feet_world(p, np.zeros(3), np.eye(3))
    torques(J, np.eye(3), np.zeros((NUM_LEGS, 3)))
