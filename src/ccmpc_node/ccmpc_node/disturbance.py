"""External horizontal force estimate for the MPC model (beyond the paper: off by default).

A sustained push is invisible to the SRBD model, so the MPC meets it only through
the state error it causes: under a constant force its plan leaves a steady velocity
error (the force cost and the velocity weight balance).  ``ExternalForceObserver``
estimates the force from the momentum balance of the base, ::

    F_ext = m dv/dt - sum_i f_i                (world frame; x and y only, where g has no part)

with ``dv/dt`` the finite difference of the CoM velocity between ticks and
``sum_i f_i`` the forces the MPC commanded at the previous tick (what it assumes it
applied), low-pass filtered with ``time_constant_s`` (longer than the 0.4 s gait cycle,
so that the trot's own periodic force imbalance averages out) and clipped to
``max_force_n``.  The MPC adds ``F_ext`` to its dynamics as a known constant force at
the CoM over the horizon (``MpcQp.set_problem``), which makes its velocity tracking
offset-free.  The estimate also takes in any systematic model error (mass, the
policy's own PD forces), which is what an offset-free MPC wants of it.
"""

from __future__ import annotations

import math

import numpy as np

from .config import ExternalForceConfig


class ExternalForceObserver:
    """Low-pass momentum-balance estimate of the horizontal force on the base (module docstring)."""

    def __init__(self, config: ExternalForceConfig, mass: float) -> None:
        self.cfg = config
        self.mass = float(mass)
        self.estimate = np.zeros(3)
        self._prev_t: float | None = None
        self._prev_v = np.zeros(3)

    def reset(self) -> None:
        self.estimate[:] = 0.0
        self._prev_t = None

    def update(self, t: float, v_com_world: np.ndarray, applied_force_sum: np.ndarray | None) -> np.ndarray:
        """Take the tick at time ``t`` (s) with CoM velocity (3,) m/s, world, and the sum of
        the ground reaction forces (3,) N, world, commanded at the previous tick (None if
        there was none); returns the estimate (3,) N (z is always 0)."""
        prev_t = self._prev_t
        self._prev_t = t
        v = np.asarray(v_com_world, dtype=float)
        prev_v = self._prev_v.copy()
        self._prev_v[:] = v
        if prev_t is None or applied_force_sum is None:
            return self.estimate
        dt = t - prev_t
        if not (0.0 < dt <= self.cfg.max_tick_gap_s):
            return self.estimate
        residual = self.mass * (v - prev_v) / dt - np.asarray(applied_force_sum, dtype=float)
        residual[2] = 0.0  # vertical: gravity and the model's own support; not estimated
        alpha = dt / (self.cfg.time_constant_s + dt)
        self.estimate += alpha * (residual - self.estimate)
        norm = math.hypot(self.estimate[0], self.estimate[1])
        if norm > self.cfg.max_force_n:
            self.estimate *= self.cfg.max_force_n / norm
        return self.estimate
