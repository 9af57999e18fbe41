"""Contact probability per foot, from the MPC contact schedule and the foot forces.

``p = w * p_schedule + (1 - w) * p_force`` with

* ``p_schedule = scheduled_contact * ramp(stance_phase)``: the MPC's reference
  contact (1 stance, 0 swing), lowered near the start and the end of a scheduled
  stance (touch-down and lift-off are the uncertain moments): with ``s`` the
  elapsed fraction of the stance and ``W`` the trust window,
  ``ramp = clip(min(s, 1 - s) / W, 0, 1)`` (as the MIT Cheetah estimator's trust);
  an unknown phase (None / NaN) means no ramp;
* ``p_force = clip((F - F_low) / (F_high - F_low), 0, 1)`` from the foot normal
  force ``F`` (N);
* ``w = schedule_weight`` when both are available, 1 with only the schedule, 0 with
  only the force, and ``fallback_probability`` for all feet when neither is.

The Kalman filter scales a foot's noise by ``1 + (1 - p) * swing_noise_factor``.
"""

from __future__ import annotations

import math

import numpy as np

from go2_common.constants import NUM_LEGS

from state_estimator_node.config import ContactConfig

_DEFAULT_CONFIG = ContactConfig()


def _floats(value) -> list[float]:
    if isinstance(value, np.ndarray):
        return [float(v) for v in value.reshape(-1).tolist()]
    return [float(v) for v in value]


def stance_phase_from_time_left(contact, phase_time_left, stance_duration_s: float) -> np.ndarray:
    """Elapsed fraction (0..1) of the current stance per foot; NaN for swing feet.

    Args:
        contact: (4,) scheduled contact, 1 stance / 0 swing (> 0.5 counts as stance).
        phase_time_left: (4,) time left in the current phase, s (``MpcOutput.phase_time_left``).
        stance_duration_s: duration of one stance, s.
    """
    return np.array(_stance_phase(_floats(contact), _floats(phase_time_left), stance_duration_s))


def _stance_phase(contact: list[float], left: list[float], stance_duration_s: float) -> list[float]:
    out = []
    for c, tl in zip(contact, left):
        if c > 0.5:
            s = 1.0 - tl / stance_duration_s
            out.append(0.0 if s < 0.0 else 1.0 if s > 1.0 else s)
        else:
            out.append(math.nan)
    return out


def contact_probability(
    scheduled_contact=None,
    foot_force_N=None,
    stance_phase=None,
    config: ContactConfig | None = None,
) -> np.ndarray:
    """Contact probability (4,) in [0, 1] per foot, leg order FR, FL, RR, RL.

    Args:
        scheduled_contact: (4,) MPC reference contact in [0, 1], or None (no schedule).
        foot_force_N: (4,) foot normal forces, N, or None (no force sensing).
            Non-finite entries count as unavailable for that foot.
        stance_phase: (4,) elapsed fraction of the scheduled stance (0..1), or None;
            NaN entries (swing feet, unknown) get no ramp.
        config: thresholds and weights (``ContactConfig`` defaults if None).
    """
    cfg = config if config is not None else _DEFAULT_CONFIG
    sched = _floats(scheduled_contact) if scheduled_contact is not None and cfg.use_schedule else None
    force = _floats(foot_force_N) if foot_force_N is not None and cfg.use_foot_force else None
    phase = _floats(stance_phase) if stance_phase is not None else None
    return np.array(_contact_probability(sched, force, phase, cfg))


def _contact_probability(
    sched: list[float] | None, force: list[float] | None, phase: list[float] | None, cfg: ContactConfig
) -> list[float]:
    fallback = cfg.fallback_probability
    if sched is None and force is None:
        return [fallback] * NUM_LEGS
    window = cfg.trust_window
    w = cfg.schedule_weight
    f_low = cfg.force_low_N
    f_span = cfg.force_high_N - cfg.force_low_N
    out = []
    for i in range(NUM_LEGS):
        p_s = None
        if sched is not None:
            p_s = min(max(sched[i], 0.0), 1.0)
            if phase is not None and window > 0.0:
                s = phase[i]
                if math.isfinite(s):
                    p_s *= min(max(min(s, 1.0 - s) / window, 0.0), 1.0)
        p_f = None
        if force is not None and math.isfinite(force[i]):
            p_f = min(max((force[i] - f_low) / f_span, 0.0), 1.0)
        if p_s is None:
            out.append(fallback if p_f is None else p_f)
        elif p_f is None:
            out.append(p_s)
        else:
            out.append(w * p_s + (1.0 - w) * p_f)
    return out
