"""Force constraints per foot: friction pyramid, unilateral and maximum normal force.

Per foot ``f = (fx, fy, fz)`` (world frame, flat ground, normal = +z) the five
rows ``g_j^T f >= t_j`` of the paper's ``C_i`` (20 x 12 for four feet)::

    j = 0:  mu fz - fx >= t_0
    j = 1:  mu fz + fx >= t_1
    j = 2:  mu fz - fy >= t_2
    j = 3:  mu fz + fy >= t_3
    j = 4:       fz    >= f_min + t_4   and   fz <= f_max

``t`` is the chance-constraint tightening (0 for the nominal MPC).  A swing foot
gets ``fz`` in ``[0, 0]`` (and ``t = 0``), which with the pyramid rows forces
``fx = fy = 0``: swing feet are handled by bounds only, so the constraint matrix
never changes (its values are constant).  ``force_bounds`` also returns bounds
for optional ``fx, fy`` box rows (``qp.MpcQp(box_rows=True)``).
"""

from __future__ import annotations

import numpy as np

#: Rows per foot in ``C_i`` (4 pyramid faces + unilateral).
ROWS_PER_FOOT = 5


def friction_rows(mu: float) -> np.ndarray:
    """(5, 3) matrix ``G`` whose rows are the ``g_j`` of the module docstring."""
    return np.array(
        [
            [-1.0, 0.0, mu],
            [1.0, 0.0, mu],
            [0.0, -1.0, mu],
            [0.0, 1.0, mu],
            [0.0, 0.0, 1.0],
        ]
    )


def constraint_matrix(mu: float, num_feet: int = 4) -> np.ndarray:
    """Dense ``C`` (5 n, 3 n), block diagonal in the feet (the paper's ``C_i``)."""
    G = friction_rows(mu)
    C = np.zeros((ROWS_PER_FOOT * num_feet, 3 * num_feet))
    for i in range(num_feet):
        C[ROWS_PER_FOOT * i : ROWS_PER_FOOT * (i + 1), 3 * i : 3 * i + 3] = G
    return C


def force_bounds(
    contact: np.ndarray, tightening: np.ndarray | None, f_min: float, f_max: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Bounds of the friction/unilateral rows and of the fx/fy box rows.

    Args:
        contact: (N, 4) bool.
        tightening: (N, 4, 5) ``t`` (or None for zero).
        f_min, f_max: normal-force bounds of a stance foot.

    Returns:
        ``(l_c, u_c, l_box, u_box)``: ``l_c, u_c`` (N, 4, 5) for the ``C`` rows and
        ``l_box, u_box`` (N, 4, 2) for the fx/fy rows.
    """
    n = contact.shape[0]
    cf = contact.astype(float)
    l_c = np.zeros((n, 4, ROWS_PER_FOOT))
    if tightening is not None:
        np.multiply(tightening, cf[:, :, None], out=l_c)
    l_c[..., 4] += cf * f_min
    u_c = np.full((n, 4, ROWS_PER_FOOT), np.inf)
    u_c[..., 4] = cf * f_max
    big = np.where(contact, np.inf, 0.0)[:, :, None]
    u_box = np.broadcast_to(big, (n, 4, 2))
    return l_c, u_c, -u_box, u_box


def project_forces(
    f: np.ndarray, contact: np.ndarray, mu: float, f_min: float, f_max: float, tightening: np.ndarray | None = None
) -> np.ndarray:
    """Make (4, 3) forces satisfy the constraints exactly (cleans solver round-off).

    Swing feet get exactly zero; for stance feet ``fz`` is clipped to
    ``[f_min + t_4, f_max]`` (``f_max`` wins if the two cross) and ``fx``/``fy``
    to the tightened pyramid at that ``fz`` (centre of the interval if empty).
    """
    out = np.zeros((4, 3))
    fl = f.tolist()
    tl = None if tightening is None else np.asarray(tightening, dtype=float).tolist()
    for leg in range(4):
        if not contact[leg]:
            continue
        t = tl[leg] if tl is not None else (0.0, 0.0, 0.0, 0.0, 0.0)
        fx, fy, fz = fl[leg]
        fz = min(max(fz, f_min + t[4]), f_max)
        fz = fz if fz > 0.0 else 0.0
        m = mu * fz
        for axis, val, t_hi, t_lo in ((0, fx, t[0], t[1]), (1, fy, t[2], t[3])):
            hi, lo = m - t_hi, t_lo - m
            out[leg, axis] = 0.5 * (lo + hi) if lo > hi else min(max(val, lo), hi)
        out[leg, 2] = fz
    return out
