"""Go2 low-level motor command (go2_common.types.MotorCommand): validation and the motor PD law.

All arrays have shape (12,), Unitree motor order FR, FL, RR, RL x (hip, thigh, calf);
units rad, rad/s, N m/rad, N m s/rad, N m.
"""

from __future__ import annotations

import numpy as np

from go2_common import constants as C

from go2_common.types import MOTOR_MODE_OFF, MOTOR_MODE_SERVO, MotorCommand
from sim_bridge_node import motor_kernel

_FIELDS = ("q", "dq", "kp", "kd", "tau", "mode")


# Bounds of the rows (q, dq, kp, kd, tau, mode) of a command stacked as a (6, 12) array.
_LOWER = np.stack([
    C.JOINT_LOWER_LIMITS, np.full(12, -C.JOINT_VELOCITY_LIMIT), np.zeros(12), np.zeros(12),
    -2.0 * C.TORQUE_LIMITS, np.full(12, float(MOTOR_MODE_OFF)),
])
_UPPER = np.stack([
    C.JOINT_UPPER_LIMITS, np.full(12, C.JOINT_VELOCITY_LIMIT), np.full(12, C.MAX_MOTOR_KP),
    np.full(12, C.MAX_MOTOR_KD), 2.0 * C.TORQUE_LIMITS, np.full(12, float(MOTOR_MODE_SERVO)),
])
_WHY = (
    "outside the joint range +- {margin} rad",
    f"above {C.JOINT_VELOCITY_LIMIT} rad/s",
    f"outside [0, {C.MAX_MOTOR_KP}]",
    f"outside [0, {C.MAX_MOTOR_KD}]",
    "above twice the torque limit",
    "not 0 or 1",
)


_BOUNDS: dict[float, tuple[np.ndarray, np.ndarray]] = {}


def _bounds(q_margin_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) bounds of the stacked rows with the joint range widened by the margin."""
    found = _BOUNDS.get(q_margin_rad)
    if found is None:
        lower, upper = _LOWER.copy(), _UPPER.copy()
        lower[0] -= q_margin_rad
        upper[0] += q_margin_rad
        found = _BOUNDS[q_margin_rad] = (lower, upper)
    return found


def validate_motor_command(cmd: MotorCommand, q_margin_rad: float = 0.1) -> tuple[bool, str]:
    """Check a command before a motor driver may use it.

    Rejects: a field that is not 12 finite numbers; mode not in {0, 1}; kp outside
    [0, MAX_MOTOR_KP] or kd outside [0, MAX_MOTOR_KD]; |tau| above twice the torque
    limit (within that, the driver clamps); |dq| above the joint velocity limit; q
    outside the joint range widened by ``q_margin_rad`` on a motor whose kp > 0 (with
    kp = 0 the position target is unused, e.g. q = 0 in damping mode, and ignored).

    Returns:
        (ok, reason): reason is "" when ok, otherwise says which field failed and why.
    """
    lower, upper = _bounds(q_margin_rad)
    if motor_kernel.AVAILABLE and motor_kernel.command_ok(cmd, lower, upper):
        return True, ""  # the usual case, compiled; any failure is diagnosed below
    try:
        rows = np.array([getattr(cmd, name) for name in _FIELDS], dtype=float)
    except (TypeError, ValueError):
        rows = None  # ragged or not numeric: find which field below
    if rows is None or rows.shape != (len(_FIELDS), C.NUM_JOINTS):
        for name in _FIELDS:
            try:
                arr = np.asarray(getattr(cmd, name), dtype=float)
            except (TypeError, ValueError):
                return False, f"{name}: not numeric"
            if arr.shape != (C.NUM_JOINTS,):
                return False, f"{name}: shape {arr.shape}, expected ({C.NUM_JOINTS},)"
        return False, "malformed command"
    # A valid command in a few vector operations (without numba); any failure is
    # diagnosed field by field below (NaN compares False, so it fails here too).
    inside = (rows >= lower) & (rows <= upper)
    inside[0] |= rows[2] <= 0.0  # kp = 0: the position target is unused
    if inside.all() and np.isfinite(rows).all() and (rows[5] == np.rint(rows[5])).all():
        return True, ""
    finite = np.isfinite(rows)
    if not finite.all():
        r, i = np.argwhere(~finite)[0]
        return False, f"{_FIELDS[r]}: NaN or inf at motor {i}"
    lower, upper = lower.copy(), upper.copy()
    unused_q = rows[2] <= 0.0
    lower[0, unused_q], upper[0, unused_q] = -np.inf, np.inf
    bad = (rows < lower) | (rows > upper)
    bad[5] |= rows[5] != np.round(rows[5])  # mode must be an integer
    if bad.any():
        r, i = np.argwhere(bad)[0]
        return False, f"{_FIELDS[r]}[{i}] = {rows[r, i]:g}: {_WHY[r].format(margin=q_margin_rad)}"
    return True, ""


def motor_torque(cmd: MotorCommand, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Torque (12,) N m the motors output for a VALID ``cmd`` at measured ``q``, ``dq`` (12,).

    ``tau_ff + kp (q_des - q) + kd (dq_des - dq)`` clamped to ``constants.TORQUE_LIMITS``;
    0 on motors in MOTOR_MODE_OFF.
    """
    if motor_kernel.AVAILABLE:
        return motor_kernel.torque(cmd, q, dq, C.TORQUE_LIMITS, MOTOR_MODE_SERVO)
    tau = cmd.tau + cmd.kp * (cmd.q - q) + cmd.kd * (cmd.dq - dq)
    np.minimum(tau, C.TORQUE_LIMITS, out=tau)
    np.maximum(tau, -C.TORQUE_LIMITS, out=tau)
    if cmd.mode.all():  # all motors in servo mode (the usual case)
        return tau
    return np.where(cmd.mode == MOTOR_MODE_SERVO, tau, 0.0)
