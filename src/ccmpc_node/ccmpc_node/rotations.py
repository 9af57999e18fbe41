"""Rotation helpers the MPC needs beyond ``go2_common.rotations``: yaw rotations
(also batched over the horizon), batched cross-product matrices and the SO(3)
exponential of the single-rigid-body integrator.

Conventions as in ``go2_common.rotations``: ``R`` maps base-frame vectors to the
world frame; quaternions, Euler angles and their conversions live there.
"""

from __future__ import annotations

import math

import numpy as np


def rot_z(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def rot_z_batch(yaws: np.ndarray) -> np.ndarray:
    """(N,) yaw angles -> (N, 3, 3) rotations about z."""
    c, s = np.cos(yaws), np.sin(yaws)
    R = np.zeros((yaws.shape[0], 3, 3))
    R[:, 0, 0] = c
    R[:, 0, 1] = -s
    R[:, 1, 0] = s
    R[:, 1, 1] = c
    R[:, 2, 2] = 1.0
    return R


_SK_ROW = np.array([0, 0, 1, 1, 2, 2])
_SK_COL = np.array([1, 2, 0, 2, 0, 1])
_SK_SRC = np.array([2, 1, 2, 0, 1, 0])
_SK_SGN = np.array([-1.0, 1.0, 1.0, -1.0, -1.0, 1.0])


def skew(v: np.ndarray) -> np.ndarray:
    """(..., 3) -> (..., 3, 3) cross-product matrices, ``skew(a) @ b = a x b``."""
    v = np.asarray(v, dtype=float)
    S = np.zeros(v.shape[:-1] + (3, 3))
    S[..., _SK_ROW, _SK_COL] = v[..., _SK_SRC] * _SK_SGN
    return S


def so3_exp(phi: np.ndarray) -> np.ndarray:
    """Rotation vector -> rotation matrix (Rodrigues)."""
    theta = math.sqrt(float(phi[0]) ** 2 + float(phi[1]) ** 2 + float(phi[2]) ** 2)
    K = skew(phi)
    if theta < 1e-9:
        return np.eye(3) + K + 0.5 * K @ K
    return np.eye(3) + (math.sin(theta) / theta) * K + ((1.0 - math.cos(theta)) / theta**2) * (K @ K)
