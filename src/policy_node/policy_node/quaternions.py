"""Batched quaternion helpers (numpy, (B, 4) w-x-y-z, rotation world <- base).

Conventions as ``go2_common.rotations`` (which works on single quaternions):
ZYX Euler angles ``R = Rz(yaw) Ry(pitch) Rx(roll)``.
"""

from __future__ import annotations

import numpy as np


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (B, 4) w-x-y-z quaternions."""
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=1)


def quat_from_rpy(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(B, 4) w-x-y-z of ZYX Euler angles (``R = Rz(yaw) Ry(pitch) Rx(roll)``)."""
    cr, sr = np.cos(0.5 * roll), np.sin(0.5 * roll)
    cp, sp = np.cos(0.5 * pitch), np.sin(0.5 * pitch)
    cy, sy = np.cos(0.5 * yaw), np.sin(0.5 * yaw)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=1)


def quat_yaw(q: np.ndarray) -> np.ndarray:
    """ZYX yaw (B,) of (B, 4) w-x-y-z quaternions."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def quat_to_rotation_vector(q: np.ndarray) -> np.ndarray:
    """Rotation vector (B, 3), rad, of (B, 4) w-x-y-z quaternions (shortest rotation)."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    q = np.where(q[:, :1] < 0.0, -q, q)
    v = q[:, 1:]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, q[:, 0])
    # angle / s -> 2 as s -> 0 (small-angle limit).
    factor = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return v * factor[:, None]


def roll_pitch_error(base_quat: np.ndarray, ref_roll_pitch: np.ndarray) -> np.ndarray:
    """(B, 2) roll/pitch part of ``q_ref^-1 q`` with q_ref = (roll_ref, pitch_ref, own yaw)."""
    q = base_quat / np.linalg.norm(base_quat, axis=1, keepdims=True)
    q_ref = quat_from_rpy(ref_roll_pitch[:, 0], ref_roll_pitch[:, 1], quat_yaw(q))
    q_ref_inv = q_ref * np.array([1.0, -1.0, -1.0, -1.0])
    return quat_to_rotation_vector(quat_multiply(q_ref_inv, q))[:, :2]


def quat_rotate_inverse(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``R(q)^T v`` for (B, 4) unit quaternions and (B, 3) vectors (world -> body)."""
    w = q[:, :1]
    u = q[:, 1:]
    return v * (2.0 * w * w - 1.0) - np.cross(u, v) * (2.0 * w) + u * (2.0 * np.sum(u * v, axis=1, keepdims=True))


def quat_to_rotation_matrix(q: np.ndarray) -> np.ndarray:
    """(B, 3, 3) rotation matrices (world <- base) of (B, 4) w-x-y-z quaternions."""
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)], axis=1)
