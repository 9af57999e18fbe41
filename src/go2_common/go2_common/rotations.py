"""Rotations: quaternion (w, x, y, z) <-> rotation matrix <-> ZYX Euler angles, projected gravity.

The IMU quaternion is the rotation world <- base (``v_world = R @ v_body``), order
**w, x, y, z** (Unitree convention).  Euler angles are ZYX (yaw, pitch, roll
applied in that order: ``R = Rz(yaw) Ry(pitch) Rx(roll)``) and returned as
``(roll, pitch, yaw)``, as the Go2 IMU's ``rpy``.  Scalar math is done with the
``math`` module (the arrays are tiny; numpy call overhead would dominate).
"""

from __future__ import annotations

import math

import numpy as np


def _unit_wxyz(quat_wxyz) -> tuple[float, float, float, float]:
    """The normalised (w, x, y, z) as floats; raises ``ValueError`` on a zero or non-finite one."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n < 1e-9:
        raise ValueError(f"invalid quaternion (w, x, y, z): {quat_wxyz!r}")
    return w / n, x / n, y / n, z / n


def normalize_quaternion(quat_wxyz) -> np.ndarray:
    """Unit quaternion (w, x, y, z); raises ``ValueError`` on a zero or non-finite one."""
    return np.array(_unit_wxyz(quat_wxyz))


def rotation_and_unit_quaternion(quat_wxyz) -> tuple[np.ndarray, np.ndarray]:
    """(R world <- base (3, 3), unit quaternion (4,)) of a (w, x, y, z) quaternion.

    Raises:
        ValueError: zero or non-finite quaternion.
    """
    w, x, y, z = _unit_wxyz(quat_wxyz)
    rot = np.array(
        [
            [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
            [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
            [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
        ]
    )
    return rot, np.array([w, x, y, z])


def quaternion_to_rotation_matrix(quat_wxyz) -> np.ndarray:
    """Rotation matrix world <- base (3, 3) of a (w, x, y, z) quaternion (normalised first)."""
    return rotation_and_unit_quaternion(quat_wxyz)[0]


def skew(v) -> np.ndarray:
    """Cross-product matrix: ``skew(a) @ b == cross(a, b)``."""
    a, b, c = (float(e) for e in v)
    return np.array([[0.0, -c, b], [c, 0.0, -a], [-b, a, 0.0]])


def rotation_matrix_to_rpy(rot: np.ndarray) -> np.ndarray:
    """(roll, pitch, yaw), rad, of ``R = Rz(yaw) Ry(pitch) Rx(roll)``; pitch in [-pi/2, pi/2]."""
    r20 = float(rot[2, 0])
    roll = math.atan2(float(rot[2, 1]), float(rot[2, 2]))
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    yaw = math.atan2(float(rot[1, 0]), float(rot[0, 0]))
    return np.array([roll, pitch, yaw])


def quaternion_to_rpy(quat_wxyz) -> np.ndarray:
    """(roll, pitch, yaw), rad, of a (w, x, y, z) quaternion (normalised first).

    Equals ``rotation_matrix_to_rpy(quaternion_to_rotation_matrix(q))`` bit for bit (the
    same float operations on the five matrix entries it reads, without building the
    matrix: ~3x faster; it runs on every LowState and MpcOutput).

    Raises:
        ValueError: zero or non-finite quaternion.
    """
    w, x, y, z = _unit_wxyz(quat_wxyz)
    r20 = 2.0 * (x * z - w * y)
    roll = math.atan2(2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, -r20)))
    yaw = math.atan2(2.0 * (x * y + w * z), 1.0 - 2.0 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def projected_gravity(quat_wxyz) -> np.ndarray:
    """Unit gravity direction in the body frame, ``R^T (0, 0, -1)`` (upright: (0, 0, -1))."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    n2 = w * w + x * x + y * y + z * z
    if not math.isfinite(n2) or n2 < 1e-18:
        raise ValueError(f"invalid quaternion (w, x, y, z): {quat_wxyz!r}")
    # -(third row of R), for a possibly non-unit quaternion (divide by the squared norm).
    return np.array(
        [
            -2.0 * (x * z - w * y) / n2,
            -2.0 * (y * z + w * x) / n2,
            -1.0 + 2.0 * (x * x + y * y) / n2,
        ]
    )


def projected_gravity_z(quat_wxyz) -> float:
    """Body-frame z of the projected gravity (``-cos(tilt)``), without building arrays."""
    w, x, y, z = (float(v) for v in quat_wxyz)
    n2 = w * w + x * x + y * y + z * z
    if not math.isfinite(n2) or n2 < 1e-18:
        raise ValueError(f"invalid quaternion (w, x, y, z): {quat_wxyz!r}")
    return -1.0 + 2.0 * (x * x + y * y) / n2


def rpy_to_rotation_matrix(rpy) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw), rad -> rotation matrix world <- base (3, 3)."""
    r, p, y = (float(a) for a in rpy)
    cr, sr = math.cos(r), math.sin(r)
    cp, sp = math.cos(p), math.sin(p)
    cy, sy = math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_matrix_to_quaternion(rot: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion (w, x, y, z) with w >= 0 (Shepperd's method:
    the branch on the largest diagonal term keeps the square root away from zero)."""
    m = np.asarray(rot, dtype=float)
    tr = m[0, 0] + m[1, 1] + m[2, 2]
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = np.array([0.25 * s, (m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s])
    elif m[0, 0] > m[1, 1] and m[0, 0] > m[2, 2]:
        s = math.sqrt(1.0 + m[0, 0] - m[1, 1] - m[2, 2]) * 2.0
        q = np.array([(m[2, 1] - m[1, 2]) / s, 0.25 * s, (m[0, 1] + m[1, 0]) / s, (m[0, 2] + m[2, 0]) / s])
    elif m[1, 1] > m[2, 2]:
        s = math.sqrt(1.0 + m[1, 1] - m[0, 0] - m[2, 2]) * 2.0
        q = np.array([(m[0, 2] - m[2, 0]) / s, (m[0, 1] + m[1, 0]) / s, 0.25 * s, (m[1, 2] + m[2, 1]) / s])
    else:
        s = math.sqrt(1.0 + m[2, 2] - m[0, 0] - m[1, 1]) * 2.0
        q = np.array([(m[1, 0] - m[0, 1]) / s, (m[0, 2] + m[2, 0]) / s, (m[1, 2] + m[2, 1]) / s, 0.25 * s])
    q /= np.linalg.norm(q)
    return q if q[0] >= 0.0 else -q


def rpy_to_quaternion(rpy) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw), rad -> unit quaternion (w, x, y, z)."""
    roll, pitch, yaw = (0.5 * float(a) for a in rpy)
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy])
