"""Periodic gait scheduler (trot by default), a pure function of time.

A leg's phase is ``phi = (t / T + offset) mod 1`` (``T`` cycle time); it is in
stance for ``phi < duty`` and in swing for ``phi >= duty``.  Derived quantities:

* **phase time left**: time until the leg's current phase (stance or swing) ends:
  ``(duty - phi) T`` in stance, ``(1 - phi) T`` in swing;
* **phase fraction**: progress through the current phase in [0, 1):
  ``phi / duty`` in stance, ``(phi - duty) / (1 - duty)`` in swing;
* **contact sequence**: contact state at the start of each MPC step,
  ``t + k dt`` for ``k = 0 .. N-1``.

Standing (``stand_when_idle`` with an idle command) puts every leg in stance
over the whole horizon; the phase time left is then reported as the stance
duration ``duty T`` and the phase fraction as 0.

Being stateless, the schedule at time ``t`` is the same online and in the
reference dataset (phase index = ``(t mod T) / dt``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from go2_common.constants import NUM_LEGS

from .config import GaitConfig

#: Snap tolerance on the phase (fraction of a cycle) so that event times computed
#: as sums of floats (0.1 + 0.1 ...) land on the intended side of a boundary.
_PHASE_EPS = 1e-9


@dataclass
class GaitState:
    """Gait quantities at one time.

    Attributes:
        phase: (4,) cycle phase in [0, 1).
        contact: (4,) bool, stance now.
        phase_time_left: (4,) s until the current phase of each leg ends.
        phase_fraction: (4,) progress in the current phase, [0, 1).
        contact_sequence: (N, 4) bool, contact at ``t + k dt``.
        standing: True if the all-stance standing mode is active.
    """

    phase: np.ndarray
    contact: np.ndarray
    phase_time_left: np.ndarray
    phase_fraction: np.ndarray
    contact_sequence: np.ndarray
    standing: bool

    @property
    def swing_fraction(self) -> np.ndarray:
        """(4,) swing progress in [0, 1) for swing legs, 0 for stance legs."""
        return np.where(self.contact, 0.0, self.phase_fraction)


class GaitScheduler:
    """Evaluates the periodic gait at a time (see the module docstring)."""

    def __init__(self, cfg: GaitConfig, horizon: int, dt: float):
        self.cfg = cfg
        self.horizon = int(horizon)
        self.dt = float(dt)
        self._T = float(cfg.cycle_time)
        self._duty = float(cfg.duty_factor)
        self._offsets = np.asarray(cfg.phase_offsets, dtype=float)
        self._k_dt = np.arange(self.horizon) * self.dt
        self._all_stance = np.ones((self.horizon, NUM_LEGS), dtype=bool)

    def is_idle(self, command: np.ndarray) -> bool:
        return bool(np.max(np.abs(command)) < self.cfg.idle_command_threshold)

    def phases(self, times: np.ndarray) -> np.ndarray:
        """(...,) times -> (..., 4) phases in [0, 1)."""
        times = np.asarray(times, dtype=float)
        phi = np.mod(times[..., None] / self._T + self._offsets + _PHASE_EPS, 1.0)
        return phi

    def contact_at(self, times: np.ndarray) -> np.ndarray:
        """(...,) times -> (..., 4) bool stance flags (gait only; no standing mode)."""
        return self.phases(times) < self._duty

    def evaluate(self, t: float, standing: bool = False) -> GaitState:
        """Gait state at time ``t``; ``standing`` selects the all-stance mode."""
        duty, T = self._duty, self._T
        if standing:
            n = NUM_LEGS
            return GaitState(
                phase=np.zeros(n),
                contact=np.ones(n, dtype=bool),
                phase_time_left=np.full(n, duty * T),
                phase_fraction=np.zeros(n),
                contact_sequence=self._all_stance.copy(),
                standing=True,
            )
        phi_seq = np.mod(np.add.outer(t / T + self._k_dt / T, self._offsets) + _PHASE_EPS, 1.0)
        contact_seq = phi_seq < duty
        phi = phi_seq[0]
        contact = contact_seq[0]
        left = np.empty(NUM_LEGS)
        frac = np.empty(NUM_LEGS)
        swing_len = 1.0 - duty
        for i in range(NUM_LEGS):
            ph = float(phi[i])
            pt = ph - _PHASE_EPS  # without the snap bias: exact to ~1e-12
            if ph < duty:
                left[i] = (duty - pt) * T
                frac[i] = pt / duty
            else:
                left[i] = (1.0 - pt) * T
                frac[i] = (pt - duty) / swing_len if swing_len > 0.0 else 0.0
        np.clip(frac, 0.0, 1.0, out=frac)
        np.maximum(left, 0.0, out=left)
        return GaitState(
            phase=phi,
            contact=contact,
            phase_time_left=left,
            phase_fraction=frac,
            contact_sequence=contact_seq,
            standing=False,
        )
