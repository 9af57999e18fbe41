"""The motor command's check and the motor PD law as compiled loops (numba), for the bridge's ticks.

``motor_command.validate_motor_command`` and ``motor_command.motor_torque`` in NumPy are
the reference: ``tests/unit/sim_bridge_node/test_motor_kernel.py`` checks these kernels
against them on valid, out-of-range, non-finite and non-integer commands.  The NumPy forms
cost ~20-45 us per tick on the development VM, nearly all of it in the overhead of ~20
calls on arrays of 12; these loops take ~1 us.  Only the verdict is computed here: a
command that fails goes through the NumPy path, which says which field failed and why.

numba compiles at the first call and caches the machine code next to this file
(``cache=True``); ``warm_up`` does it before the first tick.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is pinned in requirements/base.lock
    numba = None

AVAILABLE = numba is not None

#: Rows of the stacked bounds (``motor_command._LOWER`` / ``_UPPER``): q, dq, kp, kd, tau, mode.
_Q, _KP, _MODE = 0, 2, 5


def _command_ok(q, dq, kp, kd, tau, mode, lower, upper) -> bool:
    """True iff every field is finite and within its row of ``lower`` / ``upper`` (6, 12),
    with a motor's q unchecked where its kp <= 0, and every mode an integer."""
    for i in range(q.shape[0]):
        values = (q[i], dq[i], kp[i], kd[i], tau[i], mode[i])
        for r in range(6):
            x = values[r]
            if not math.isfinite(x):
                return False
            if r == _Q and kp[i] <= 0.0:
                continue  # the position target is unused
            if x < lower[r, i] or x > upper[r, i]:
                return False
        if mode[i] != math.floor(mode[i]):
            return False
    return True


def _torque(q_des, dq_des, kp, kd, tau_ff, mode, q, dq, limits, servo, out) -> None:
    """``out = clip(tau_ff + kp (q_des - q) + kd (dq_des - dq), +-limits)``, 0 where mode != servo."""
    for i in range(q.shape[0]):
        if mode[i] != servo:
            out[i] = 0.0
            continue
        t = tau_ff[i] + kp[i] * (q_des[i] - q[i]) + kd[i] * (dq_des[i] - dq[i])
        out[i] = min(max(t, -limits[i]), limits[i])


if AVAILABLE:
    _command_ok = numba.njit(cache=True)(_command_ok)
    _torque = numba.njit(cache=True)(_torque)


def _f64(x) -> np.ndarray | None:
    """``x`` as a contiguous float64 (12,) array, or None when it is not one (the NumPy
    path then finds out what is wrong with it)."""
    try:
        arr = np.ascontiguousarray(x, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    return arr if arr.shape == (12,) else None


def command_ok(cmd, lower: np.ndarray, upper: np.ndarray) -> bool:
    """The verdict of ``validate_motor_command`` (True: valid) for bounds ``lower`` / ``upper``."""
    fields = [_f64(getattr(cmd, name, None)) for name in ("q", "dq", "kp", "kd", "tau", "mode")]
    if any(f is None for f in fields):
        return False
    return bool(_command_ok(*fields, lower, upper))


def torque(cmd, q: np.ndarray, dq: np.ndarray, limits: np.ndarray, servo: int) -> np.ndarray:
    """Fresh (12,) motor torque of a VALID ``cmd`` (``motor_command.motor_torque``)."""
    out = np.empty(12)
    _torque(np.ascontiguousarray(cmd.q, dtype=np.float64), np.ascontiguousarray(cmd.dq, dtype=np.float64),
            np.ascontiguousarray(cmd.kp, dtype=np.float64), np.ascontiguousarray(cmd.kd, dtype=np.float64),
            np.ascontiguousarray(cmd.tau, dtype=np.float64), np.ascontiguousarray(cmd.mode, dtype=np.float64),
            np.ascontiguousarray(q, dtype=np.float64), np.ascontiguousarray(dq, dtype=np.float64),
            limits, float(servo), out)
    return out


def warm_up() -> None:
    """Compile (or load from the cache) both kernels now, not in the first tick."""
    z = np.zeros(12)
    bounds = np.zeros((6, 12))
    _command_ok(z, z, z, z, z, z, bounds, bounds)
    _torque(z, z, z, z, z, z, z, z, z, 1.0, np.empty(12))
