"""The chance-constraint tightening as one compiled loop (numba), for the 500 Hz node.

``ChanceTightener.tighten`` in NumPy (``chance.py``) is the reference: it spells out
the maths in array form, and ``tests/unit/ccmpc_node/test_chance_kernel.py`` checks
this kernel against it to 1e-12.  The NumPy form costs ~0.17 ms per MPC cycle on the
development VM, almost all of it in the overhead of ~60 calls on arrays of 6 x 6 and
smaller; the same arithmetic in one compiled loop takes ~0.01 ms
(``scripts/bench_ccmpc.py``).  Shapes and frames as in ``chance.py``: N steps, 4 feet,
5 friction-pyramid rows, the velocity sub-state [omega, v] (6), all in each step's
reference-yaw frame.

numba compiles the kernel at the first call (~2 s) and caches the machine code next
to this file (``cache=True``), so later processes load it in milliseconds.
"""

from __future__ import annotations

import math

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is pinned in requirements/base.lock
    numba = None

AVAILABLE = numba is not None


def _congruence(A, S, tmp, out):
    """``out = A S A^T`` for 6 x 6 matrices (``tmp``: scratch), in two passes."""
    for p in range(6):
        for q in range(6):
            acc = 0.0
            for j in range(6):
                acc += A[p, j] * S[j, q]
            tmp[p, q] = acc
    for p in range(6):
        for q in range(6):
            acc = 0.0
            for j in range(6):
                acc += tmp[p, j] * A[q, j]
            out[p, q] = acc


def _tighten(u_yaw, Bw_yaw, K, B_lin, dt_Ib_inv, var_r, var_I, var_m_coef, sigma_w, yaw_step,
             tighten_first_step, G_yaw, step_multiplier, contact, max_tightening):
    """Tightening (N, 4, 5) and covariances Sigma_k (N, 6, 6).

    Args:
        u_yaw: (N, 4, 3) previous forces, yaw frame, N.
        Bw_yaw: (N, 4, 3, 3) ``dt I_b^-1 [r_yaw]x``.
        K: (N, 12, 6) feedback gains.
        B_lin: (3, 12) ``dt / m`` blocks of the linear-velocity rows.
        dt_Ib_inv: (3, 3) ``dt I_b^-1``.
        var_r: (3,) foot-position variances; var_I: (3,) inertia variances divided by
            ``dt^2``; var_m_coef: ``var_m (dt / m^2)^2``.
        sigma_w: (6, 6) process noise.
        yaw_step: yaw increment per step, rad.
        tighten_first_step: Sigma_0 = Sigma_w (else 0).
        G_yaw: (N, 5, 3) pyramid rows in each step's yaw frame.
        step_multiplier: (N,) PhiInv factor of each step (by its number of stance feet).
        contact: (N, 4) stance plan (1.0 / 0.0).
        max_tightening: cap, N.
    """
    n = u_yaw.shape[0]
    t_out = np.zeros((n, 4, 5))
    sigma_out = np.zeros((n, 6, 6))
    W = np.zeros((n, 6, 6))
    Acl = np.zeros((n, 6, 6))
    M = np.zeros((3, 3))
    S = np.zeros((3, 3))
    tmp = np.zeros((6, 6))
    tmp2 = np.zeros((6, 6))
    tb = np.zeros(3)
    c, s = math.cos(yaw_step), math.sin(yaw_step)
    rotate = yaw_step != 0.0
    T = np.eye(6)
    if rotate:  # blkdiag(Rz(yaw_step)^T, Rz(yaw_step)^T)
        T[0, 0] = c
        T[1, 1] = c
        T[3, 3] = c
        T[4, 4] = c
        T[0, 1] = s
        T[3, 4] = s
        T[1, 0] = -s
        T[4, 3] = -s
    for k in range(n):
        # --- process noise W_k (chance.ChanceTightener.process_noise)
        M[:, :] = 0.0
        tb[:] = 0.0
        F0 = 0.0
        F1 = 0.0
        F2 = 0.0
        for i in range(4):
            a, b, cc = u_yaw[k, i, 0], u_yaw[k, i, 1], u_yaw[k, i, 2]
            F0 += a
            F1 += b
            F2 += cc
            # [f]x
            S[0, 0] = 0.0
            S[0, 1] = -cc
            S[0, 2] = b
            S[1, 0] = cc
            S[1, 1] = 0.0
            S[1, 2] = -a
            S[2, 0] = -b
            S[2, 1] = a
            S[2, 2] = 0.0
            for p in range(3):
                for q in range(3):
                    acc = 0.0
                    for j in range(3):
                        acc += S[p, j] * var_r[j] * S[q, j]
                    M[p, q] += acc
            for p in range(3):
                tb[p] += Bw_yaw[k, i, p, 0] * a + Bw_yaw[k, i, p, 1] * b + Bw_yaw[k, i, p, 2] * cc
        # sum_i Bw_i f_i = dt I_b^-1 tau: var_I comes divided by dt^2 (see the docstring).
        for p in range(3):
            M[p, p] += var_I[p] * tb[p] * tb[p]
        Fv = (F0, F1, F2)
        for p in range(6):
            for q in range(6):
                W[k, p, q] = sigma_w[p, q]
        for p in range(3):
            for q in range(3):
                acc = 0.0
                for j in range(3):
                    for l in range(3):
                        acc += dt_Ib_inv[p, j] * M[j, l] * dt_Ib_inv[q, l]
                W[k, p, q] += acc
                W[k, 3 + p, 3 + q] += var_m_coef * Fv[p] * Fv[q]
        # --- closed loop A_k = I - B_k K_k, B_k = [Bw blocks; B_lin]
        for p in range(6):
            for q in range(6):
                acc = 0.0
                for i in range(4):
                    for j in range(3):
                        bcol = Bw_yaw[k, i, p, j] if p < 3 else B_lin[p - 3, 3 * i + j]
                        acc += bcol * K[k, 3 * i + j, q]
                Acl[k, p, q] = (1.0 if p == q else 0.0) - acc
        if rotate:
            for p in range(6):
                for q in range(6):
                    acc = 0.0
                    for j in range(6):
                        acc += T[p, j] * Acl[k, j, q]
                    tmp[p, q] = acc
            for p in range(6):
                for q in range(6):
                    Acl[k, p, q] = tmp[p, q]
            _congruence(T, W[k], tmp, tmp2)
            W[k, :, :] = tmp2
    # --- covariance propagation (chance.ChanceTightener.covariances)
    if tighten_first_step:
        for p in range(6):
            for q in range(6):
                sigma_out[0, p, q] = sigma_w[p, q]
    for k in range(1, n):
        # Sigma_k = A_{k-1} Sigma_{k-1} A_{k-1}^T + W_{k-1}; Sigma_1 from Sigma_0.
        _congruence(Acl[k - 1], sigma_out[k - 1], tmp, tmp2)
        sigma_out[k, :, :] = tmp2 + W[k - 1]
    # --- row standard deviations and the tightening (chance.ChanceTightener.row_std)
    gk = np.zeros(6)
    for k in range(n):
        for i in range(4):
            factor = step_multiplier[k] * contact[k, i]
            for r in range(5):
                for q in range(6):
                    gk[q] = (G_yaw[k, r, 0] * K[k, 3 * i, q] + G_yaw[k, r, 1] * K[k, 3 * i + 1, q]
                             + G_yaw[k, r, 2] * K[k, 3 * i + 2, q])
                var = 0.0
                for p in range(6):
                    acc = 0.0
                    for q in range(6):
                        acc += sigma_out[k, p, q] * gk[q]
                    var += gk[p] * acc
                value = math.sqrt(var if var > 0.0 else 0.0) * factor
                t_out[k, i, r] = value if value < max_tightening else max_tightening
    return t_out, sigma_out


if AVAILABLE:
    _congruence = numba.njit(cache=True)(_congruence)
tighten = numba.njit(cache=True, fastmath=False)(_tighten) if AVAILABLE else None


def warm_up() -> None:
    """Compile (or load from the cache) the kernel now, not in the first control cycle."""
    if tighten is None:
        return
    n = 2
    tighten(np.zeros((n, 4, 3)), np.zeros((n, 4, 3, 3)), np.zeros((n, 12, 6)), np.zeros((3, 12)),
            np.eye(3), np.ones(3), np.ones(3), 1.0, np.eye(6), 0.0, False, np.zeros((n, 5, 3)),
            np.zeros(n), np.zeros((n, 4)), 1.0)
