"""The MPC's joint references (``CcmpcController._joint_references``) as one compiled loop (numba).

The NumPy form (leg IK of ``go2_common.leg_kinematics``, one batched 3 x 3 solve for
the joint velocities, the limits' clips) is the reference: it handles every case,
and ``tests/unit/ccmpc_node/test_joint_reference_kernel.py`` checks this kernel
against it to 1e-12.  In NumPy the ~40 calls on arrays of 4 x 3 cost ~0.25 ms per
MPC cycle on the development VM, almost all of it call overhead; the same arithmetic
in one compiled loop takes a few microseconds.

The kernel covers the common case only and says when it does not apply: a foot
reference outside a leg's workspace (the reference then projects it onto the
workspace) or a (near) singular leg Jacobian (damped least squares).  The caller
then takes the NumPy path for the whole cycle.

numba compiles at the first call (~1 s) and caches the machine code next to this file
(``cache=True``); ``warm_up`` does that before the first control cycle.
"""

from __future__ import annotations

import math

import numpy as np

from go2_common import leg_kernel
from go2_common import leg_kinematics as lk
from go2_common.constants import JOINT_LOWER_LIMITS, JOINT_UPPER_LIMITS, JOINT_VELOCITY_LIMIT

try:
    import numba
except ImportError:  # pragma: no cover - numba is pinned in requirements/base.lock
    numba = None

AVAILABLE = numba is not None

#: Leg geometry the kernel takes as arguments (from ``leg_kinematics``, the one home).
GEOMETRY = np.array([lk._L1, lk._L2, lk._L3, lk.MAX_LEG_REACH, lk._MIN_LEG_REACH, lk._REACH_TOL])
#: A joint velocity above this (rad/s) means a (near) singular leg: NumPy's damped path.
SINGULAR_DQ = 1e3


def _wrap(angle):
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _joint_references(foot_ref, foot_vel, p, v, R, w, J, p_ik, R_ik, hip, side, geometry,
                      q_low, q_high, dq_limit, q_out, dq_out):
    """Fill ``q_out`` (12,) and ``dq_out`` (12,); return 0, or 1 where a foot is out of its
    workspace, 2 where a leg Jacobian is (near) singular (outputs then undefined).

    Frames and shapes as ``CcmpcController._joint_references``: foot references (4, 3) and
    the base state in the world frame, ``J`` (4, 3, 3) the legs' Jacobians (base frame)."""
    l1, l2, l3, reach, min_reach, tol = (geometry[0], geometry[1], geometry[2], geometry[3],
                                         geometry[4], geometry[5])
    wx, wy, wz = w[0], w[1], w[2]
    for leg in range(4):
        # rel_b = R_ik^T (foot - p_ik) - hip: the foot relative to the hip, base frame.
        d0 = foot_ref[leg, 0] - p_ik[0]
        d1 = foot_ref[leg, 1] - p_ik[1]
        d2 = foot_ref[leg, 2] - p_ik[2]
        x = R_ik[0, 0] * d0 + R_ik[1, 0] * d1 + R_ik[2, 0] * d2 - hip[leg, 0]
        y = R_ik[0, 1] * d0 + R_ik[1, 1] * d1 + R_ik[2, 1] * d2 - hip[leg, 1]
        z = R_ik[0, 2] * d0 + R_ik[1, 2] * d1 + R_ik[2, 2] * d2 - hip[leg, 2]
        b2 = y * y + z * z - l1 * l1
        r2 = x * x + b2
        if not (math.isfinite(r2) and b2 >= -2.0 * l1 * tol and r2 <= (reach + tol) ** 2
                and math.sqrt(max(r2, 0.0)) >= min_reach - tol):
            return 1
        b = math.sqrt(max(b2, 0.0))
        cos_q3 = (r2 - l2 * l2 - l3 * l3) / (2.0 * l2 * l3)
        q3 = -math.acos(min(1.0, max(-1.0, cos_q3)))
        q2 = math.atan2(-x, b) - math.atan2(l3 * math.sin(q3), l2 + l3 * math.cos(q3))
        q1 = math.atan2(z, y) - math.atan2(-b, side[leg] * l1)
        q_out[3 * leg] = _wrap(q1)
        q_out[3 * leg + 1] = _wrap(q2)
        q_out[3 * leg + 2] = q3
        # Foot velocity relative to the base, base frame: R^T (v_foot - v - w x (foot - p)).
        e0 = foot_ref[leg, 0] - p[0]
        e1 = foot_ref[leg, 1] - p[1]
        e2 = foot_ref[leg, 2] - p[2]
        u0 = foot_vel[leg, 0] - v[0] - (wy * e2 - wz * e1)
        u1 = foot_vel[leg, 1] - v[1] - (wz * e0 - wx * e2)
        u2 = foot_vel[leg, 2] - v[2] - (wx * e1 - wy * e0)
        c0 = R[0, 0] * u0 + R[1, 0] * u1 + R[2, 0] * u2
        c1 = R[0, 1] * u0 + R[1, 1] * u1 + R[2, 1] * u2
        c2 = R[0, 2] * u0 + R[1, 2] * u1 + R[2, 2] * u2
        # J dq = c by Cramer's rule (3 x 3).
        a, bb, c, dd, e, f, g, h, i = (J[leg, 0, 0], J[leg, 0, 1], J[leg, 0, 2], J[leg, 1, 0], J[leg, 1, 1],
                                       J[leg, 1, 2], J[leg, 2, 0], J[leg, 2, 1], J[leg, 2, 2])
        co0 = e * i - f * h
        co1 = f * g - dd * i
        co2 = dd * h - e * g
        det = a * co0 + bb * co1 + c * co2
        if det == 0.0 or not math.isfinite(det):
            return 2
        s0 = (c0 * co0 + bb * (f * c2 - c1 * i) + c * (c1 * h - e * c2)) / det
        s1 = (a * (c1 * i - f * c2) + c0 * co1 + c * (dd * c2 - c1 * g)) / det
        s2 = (a * (e * c2 - c1 * h) + bb * (c1 * g - dd * c2) + c0 * co2) / det
        if not (abs(s0) < SINGULAR_DQ and abs(s1) < SINGULAR_DQ and abs(s2) < SINGULAR_DQ):
            return 2
        dq_out[3 * leg] = s0
        dq_out[3 * leg + 1] = s1
        dq_out[3 * leg + 2] = s2
    for j in range(12):
        q_out[j] = min(q_high[j], max(q_low[j], q_out[j]))
        dq_out[j] = min(dq_limit, max(-dq_limit, dq_out[j]))
    return 0


if AVAILABLE:
    _wrap = numba.njit(cache=True)(_wrap)
joint_references = (numba.njit(cache=True, fastmath=False)(_joint_references) if AVAILABLE
                    else _joint_references)


class JointReferenceKernel:
    """``joint_references`` with the Go2's constants and output buffers bound.

    ``__call__`` returns fresh ``(q_ref, dq_ref)`` arrays (12,), or None where the kernel
    does not apply (see the module docstring)."""

    def __init__(self) -> None:
        self._low = np.ascontiguousarray(JOINT_LOWER_LIMITS, dtype=float)
        self._high = np.ascontiguousarray(JOINT_UPPER_LIMITS, dtype=float)
        self._dq_limit = float(JOINT_VELOCITY_LIMIT)

    def __call__(self, foot_ref, foot_vel, p, v, R, w, J, p_ik, R_ik):
        q_out, dq_out = np.empty(12), np.empty(12)
        code = joint_references(foot_ref, foot_vel, p, v, R, w, J, p_ik, R_ik, leg_kernel.HIP, leg_kernel.SIDE, GEOMETRY,
                                self._low, self._high, self._dq_limit, q_out, dq_out)
        return None if code else (q_out, dq_out)

    def warm_up(self) -> None:
        """Compile (or load from the cache) now, not in the first control cycle."""
        z = np.zeros((4, 3))
        self(z, z, np.zeros(3), np.zeros(3), np.eye(3), np.zeros(3), np.tile(np.eye(3), (4, 1, 1)),
             np.zeros(3), np.eye(3))
