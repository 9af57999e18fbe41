"""When a training run counts as converged (standard library only: the plotting script and
the model card read it without importing torch)."""

from __future__ import annotations

import math
import statistics

#: A run counts as converged when its mean reward changed by less than this fraction
#: over the last ``PLATEAU_WINDOW`` of its iterations (``reward_plateau``).
PLATEAU_TOLERANCE = 0.02
PLATEAU_WINDOW = 0.2


def reward_plateau(rows: list[dict], window: float = PLATEAU_WINDOW, key: str = "mean_reward") -> float | None:
    """Relative change of the mean episode reward over the last ``window`` of the
    iterations: ``(r_end - r_start) / |r_end|``, each ``r`` the mean over 5 % of the
    iterations at that end of the window (to average out iteration noise).  None for
    fewer than 20 rows or a zero final reward."""
    values = [float(r[key]) for r in rows if r.get(key) not in (None, "") and math.isfinite(float(r[key]))]
    if len(values) < 20:
        return None
    n_window = max(2, int(round(window * len(values))))
    n_avg = max(1, int(round(0.05 * len(values))))
    tail = values[-n_window:]
    start, end = statistics.mean(tail[:n_avg]), statistics.mean(tail[-n_avg:])
    return None if end == 0 else (end - start) / abs(end)
