"""Chance-constraint tightening after Trivedi et al. 2025 (RA-L).

Model of the uncertainty (see ``config.ChanceConfig``)::

    omega_{k+1} = omega_k + dt I_w(theta)^-1 sum_i r_i(theta) x f_i + w_omega
    v_{k+1}     = v_k + dt sum_i f_i / m(theta) + dt g + w_v

i.e. the velocity sub-state ``y = [omega, v]`` of the linearised SRBD, whose
transition matrix is the identity and whose input matrix ``B_k`` (6 x 12) is
rows 6..11 of the MPC's ``B_d``.  ``theta = (Ixx, Iyy, Izz, m, r_1..r_4)`` (16)
~ N(theta_nominal, Sigma_theta); ``w ~ N(0, Sigma_w)``.

With a feedback ``u = v - K_k (y - y_bar)`` the deviation covariance obeys
(first-order Taylor expansion in theta about the nominal, at the forces
``u_k`` of the previous MPC solution)::

    Sigma_0     = 0      (the current state is measured; ``tighten_first_step``: Sigma_w)
    Sigma_{k+1} = (I - B_k K_k) Sigma_k (I - B_k K_k)^T + C_k Sigma_theta C_k^T + Sigma_w
    C_k         = d (B_k(theta) u_k) / d theta       (6 x 16, analytic, below)

and the control covariance is ``K_k Sigma_k K_k^T``.  Each stance-foot row
``g^T f >= 0`` is replaced by ``g^T f >= t`` with::

    t = PhiInv(1 - (1 - alpha) / (5 n_contact)) * sqrt(g^T K_k Sigma_k K_k^T g)

(Boole's inequality over the ``5 n_contact`` rows of the step; ``n_contact`` the
number of stance feet at step k).

Frames: the propagation runs in each step's reference-yaw frame (x forward, y
left, z up), where ``Sigma_w`` (anisotropic: forward/lateral), the LQR weights
and the nominal footprint are defined; the world-frame pyramid rows are rotated
into it (``g_yaw = Rz^T g``) and the covariance is carried from one step's frame
to the next.

Feedback gain (``ChanceConfig.feedback_gain``), in the yaw frame for the
nominal footprint, cached:

* ``"dare"`` (as the reference implementation): one stationary LQR gain of
  ``y+ = y + B u`` for the whole horizon, with ``B`` the input matrix of *all
  four* feet (the reference code takes the velocity rows of its discretised
  ``B``, which carries every foot whatever the contact plan; contacts enter only
  through the bounds), by ``dare_gain``.  The feedback is thus spread over four
  feet, and the margins apply to the stance feet's rows only.
* ``"finite_horizon"``: a time-varying gain over the horizon's contact
  sequence (backward recursion from ``S_N = Q_lqr``).

Analytic ``C_k`` (``R = Rz(psi_k)``, ``I_b`` body inertia, ``tau = sum r_i x f_i``)::

    d omega / d I_jj = -dt (R I_b^-1)[:, j] (I_b^-1 R^T tau)_j
    d v / d m        = -dt sum_i f_i / m^2
    d omega / d r_i  = -dt I_w^-1 [f_i]x
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import norm

from go2_common.constants import NUM_LEGS

from . import chance_kernel
from .config import ChanceConfig
from .constraints import ROWS_PER_FOOT, friction_rows
from .rotations import skew

#: Number of uncertain parameters: inertia 3, mass 1, feet 12.
NUM_PARAMS = 16
#: Dimension of the velocity sub-state [omega, v].
SUB_DIM = 6


def tightening_multiplier(alpha: float, n_contact: int, rows_per_foot: int = ROWS_PER_FOOT) -> float:
    """``PhiInv(1 - (1 - alpha) / (rows_per_foot n_contact))`` (0 for no contact)."""
    if n_contact <= 0:
        return 0.0
    return float(norm.ppf(1.0 - (1.0 - alpha) / (rows_per_foot * n_contact)))


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (faster than ``np.cross`` for small arrays)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast(a, b).shape)
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def parameter_jacobian(u: np.ndarray, r: np.ndarray, Ib_inv: np.ndarray, mass: float, dt: float) -> np.ndarray:
    """``C_k = d(B_k(theta) u_k)/d theta`` for all steps, in each step's yaw frame.

    In the yaw frame (``R = I``) the expressions of the module docstring read
    ``d omega/d I_jj = -dt I_b^-1[:, j] (I_b^-1 tau)_j``,
    ``d v/d m = -dt sum f / m^2``, ``d omega/d r_i = -dt I_b^-1 [f_i]x``.

    Args:
        u: (N, 4, 3) forces (yaw frame).
        r: (N, 4, 3) feet relative to the CoM (yaw frame).
        Ib_inv: (3, 3) inverse body inertia.
        mass: kg.
        dt: s.

    Returns:
        (N, 6, 16).
    """
    n = u.shape[0]
    C = np.zeros((n, SUB_DIM, NUM_PARAMS))
    tau = cross3(r, u).sum(axis=1)  # (N, 3)
    tb = tau @ Ib_inv.T  # I_b^-1 tau, (N, 3)
    C[:, 0:3, 0:3] = -dt * Ib_inv[None, :, :] * tb[:, None, :]
    C[:, 3:6, 3] = (-dt / (mass * mass)) * u.sum(axis=1)
    blocks = np.matmul(-dt * Ib_inv, skew(u))  # (N, 4, 3, 3)
    C[:, 0:3, 4:] = np.swapaxes(blocks, 1, 2).reshape(n, 3, 3 * NUM_LEGS)
    return C


def finite_horizon_lqr(B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Gains ``K_k`` (N, m, n) of ``y+ = y + B_k u`` by the backward Riccati recursion."""
    n_steps, n_x, _ = B.shape
    S = Q.copy()
    K = np.zeros((n_steps, B.shape[2], n_x))
    for k in range(n_steps - 1, -1, -1):
        Bk = B[k]
        if not np.any(Bk):
            S = Q + S
            continue
        BtS = Bk.T @ S
        Kk = np.linalg.solve(R + BtS @ Bk, BtS)
        Acl = np.eye(n_x) - Bk @ Kk
        S = Q + Acl.T @ S @ Acl + Kk.T @ R @ Kk
        S = 0.5 * (S + S.T)
        K[k] = Kk
    return K


def dare_gain(B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Stationary LQR gain ``K`` (m, n) of ``y+ = y + B u`` with costs ``Q``, ``R``.

    From scipy's direct DARE solver (``solve_discrete_are``, ~20 ms) where the DARE has a
    stabilising solution; else (an uncontrollable mode, e.g. feet that cannot push on a
    state) from the value iteration ``dare_gain_iterative``, whose gain converges where
    ``S`` need not.  The iteration needs ~5e4 steps (~1 s) for the Go2's default
    weights, which in the first MPC tick cost a second of realtime control."""
    import scipy.linalg  # noqa: PLC0415

    if not np.any(B):
        return np.zeros((B.shape[1], B.shape[0]))
    try:
        S = scipy.linalg.solve_discrete_are(np.eye(B.shape[0]), B, Q, R)
        K = np.linalg.solve(R + B.T @ S @ B, B.T @ S)
    except (np.linalg.LinAlgError, ValueError):
        K = None
    if K is None or not np.all(np.isfinite(K)):
        return dare_gain_iterative(B, Q, R)
    return K


def dare_gain_iterative(B: np.ndarray, Q: np.ndarray, R: np.ndarray, tol: float = 1e-9,
                        max_iter: int = 100_000) -> np.ndarray:
    """``dare_gain`` by value iteration (also the tests' independent reference).

    Iterates ``S <- Q + A_cl^T S A_cl + K^T R K`` (``A = I``) until ``K`` changes
    by less than ``tol`` (max-abs, relative to ``|K|``); see the module docstring
    for why the gain converges where ``S`` need not.  Raises ``RuntimeError`` if
    it does not converge within ``max_iter``.
    """
    n_x = B.shape[0]
    if not np.any(B):
        return np.zeros((B.shape[1], n_x))
    S = Q.copy()
    K = np.zeros((B.shape[1], n_x))
    eye = np.eye(n_x)
    for _ in range(max_iter):
        BtS = B.T @ S
        K_new = np.linalg.solve(R + BtS @ B, BtS)
        Acl = eye - B @ K_new
        S = Q + Acl.T @ S @ Acl + K_new.T @ R @ K_new
        S = 0.5 * (S + S.T)
        if np.max(np.abs(K_new - K)) <= tol * max(1.0, np.max(np.abs(K_new))):
            return K_new
        K = K_new
    raise RuntimeError("the DARE gain did not converge")


class ChanceTightener:
    """Computes the tightening ``t`` (N, 4, 5) for one MPC solve.

    Args:
        cfg: chance-constraint configuration.
        mu: friction-pyramid coefficient.
        mass: kg; inertia_body: (3, 3).
        dt: MPC step, s; horizon: N.
        nominal_r_yaw: (4, 3) nominal feet relative to the CoM in the yaw frame
            (for the feedback gains).
        compiled: compute ``tighten`` with the compiled kernel (``chance_kernel``, the
            default where numba is installed) instead of the NumPy reference below.
    """

    def __init__(
        self,
        cfg: ChanceConfig,
        mu: float,
        mass: float,
        inertia_body: np.ndarray,
        dt: float,
        horizon: int,
        nominal_r_yaw: np.ndarray,
        cache_size: int = 512,
        compiled: bool = chance_kernel.AVAILABLE,
    ):
        if compiled and not chance_kernel.AVAILABLE:
            raise ValueError("compiled=True needs numba (requirements/base.lock)")
        self.compiled = bool(compiled)
        if self.compiled:
            chance_kernel.warm_up()
        self.cfg = cfg
        self.G = friction_rows(mu)
        self.mass = float(mass)
        self.Ib = np.asarray(inertia_body, dtype=float)
        self.Ib_inv = np.linalg.inv(self.Ib)
        self.dt = float(dt)
        self.horizon = int(horizon)
        self.nominal_r_yaw = np.asarray(nominal_r_yaw, dtype=float)
        self.multipliers = np.array([tightening_multiplier(cfg.alpha, n) for n in range(NUM_LEGS + 1)])
        self.sigma_theta_diag = cfg.sigma_theta_diag()
        self.sigma_w = np.diag(cfg.sigma_w_diag())
        self.Q_lqr = np.diag(np.asarray(cfg.lqr_state_weights, dtype=float))
        self.R_lqr = cfg.lqr_force_weight * np.eye(3 * NUM_LEGS)
        self.max_tightening = float(cfg.max_tightening)
        self._cache: dict[bytes, np.ndarray] = {}
        self._stationary_gain: np.ndarray | None = None
        self._cache_size = int(cache_size)
        # Nominal yaw-frame input matrix of the velocity sub-model (all feet in stance).
        B = np.zeros((SUB_DIM, 3 * NUM_LEGS))
        B[0:3] = self.dt * (self.Ib_inv @ skew(self.nominal_r_yaw)).transpose(1, 0, 2).reshape(3, -1)
        B[3:6] = self.dt / self.mass * np.tile(np.eye(3), NUM_LEGS)
        self._B_nominal = B
        self.last_sigma: np.ndarray | None = None
        self._eye6 = np.eye(SUB_DIM)[None]
        self._dt_Ib_inv = self.dt * self.Ib_inv
        self._B_lin = self.dt / self.mass * np.tile(np.eye(3), NUM_LEGS)
        self._m_dt_Ib_inv = -self.dt * self.Ib_inv
        st = self.sigma_theta_diag
        self._var_I = st[0:3]
        self._var_m_coef = st[3] * (self.dt / (self.mass * self.mass)) ** 2
        self._var_r = st[4:7]
        self._iso_r = bool(np.all(self._var_r == self._var_r[0]))
        self._eye3 = np.eye(3)
        self._zero6 = np.zeros((SUB_DIM, SUB_DIM))
        self._T = np.eye(SUB_DIM)
        if not np.allclose(st[4:].reshape(NUM_LEGS, 3), self._var_r):
            raise ValueError("foot-position variances must be the same for every leg")
        if cfg.feedback_gain == "dare":
            self._dare_gain()  # now, not in the first control cycle that needs it

    # ------------------------------------------------------------------ gains
    def gains_yaw_frame(self, contact_seq: np.ndarray) -> np.ndarray:
        """(N, 12, 6) LQR gains for the contact sequence (yaw frame, cached)."""
        key = np.ascontiguousarray(contact_seq, dtype=bool).tobytes()
        K = self._cache.get(key)
        if K is None:
            mask = np.repeat(contact_seq.astype(float), 3, axis=1)  # (N, 12)
            B = self._B_nominal[None, :, :] * mask[:, None, :]
            if self.cfg.feedback_gain == "dare":
                K = np.broadcast_to(self._dare_gain(), (contact_seq.shape[0],) + self._dare_gain().shape)
            else:
                K = finite_horizon_lqr(B, self.Q_lqr, self.R_lqr)
            if len(self._cache) >= self._cache_size:
                self._cache.clear()
            self._cache[key] = K
        return K

    def _dare_gain(self) -> np.ndarray:
        """The DARE gain (12, 6) of the nominal four-foot input matrix (computed once)."""
        if self._stationary_gain is None:
            self._stationary_gain = dare_gain(self._B_nominal, self.Q_lqr, self.R_lqr)
        return self._stationary_gain

    # ------------------------------------------------------------- tightening
    def process_noise(self, r_yaw: np.ndarray, u_yaw: np.ndarray, Bw_yaw: np.ndarray | None = None) -> np.ndarray:
        """(N, 6, 6) ``C_k Sigma_theta C_k^T + Sigma_w`` without forming ``C_k``.

        Block structure of ``C_k`` (``parameter_jacobian``): the omega rows depend
        on inertia and feet, the v rows on the mass only, so with
        ``D_r = diag(var_r)`` the foot-position variances::

            W_omega = dt^2 I_b^-1 (sum_i [f_i]x D_r [f_i]x^T + diag(var_I (I_b^-1 tau)^2)) I_b^-1
            W_v     = var_m (dt / m^2)^2 F F^T,    F = sum_i f_i

        and for isotropic ``D_r = s^2 I``: ``sum_i [f_i]x [f_i]x^T = sum_i |f_i|^2 I - f_i f_i^T``.

        Args:
            r_yaw: (N, 4, 3) feet relative to the CoM (yaw frame).
            u_yaw: (N, 4, 3) forces (yaw frame).
            Bw_yaw: optional (N, 4, 3, 3) ``dt I_b^-1 [r_yaw]x`` (then
                ``I_b^-1 tau = sum_i Bw_yaw_i f_i / dt`` without a cross product).
        """
        n = u_yaw.shape[0]
        if self._iso_r:
            ff = np.matmul(np.swapaxes(u_yaw, 1, 2), u_yaw)  # (N, 3, 3) sum_i f_i f_i^T
            M = (self._var_r[0] * np.trace(ff, axis1=1, axis2=2))[:, None, None] * self._eye3 - self._var_r[0] * ff
        else:
            Su = skew(u_yaw)
            M = np.matmul(Su * self._var_r, np.swapaxes(Su, -1, -2)).sum(axis=1)
        if Bw_yaw is not None:
            tb = np.matmul(Bw_yaw, u_yaw[..., None]).sum(axis=1)[..., 0] * (1.0 / self.dt)  # I_b^-1 tau
        else:
            tb = cross3(r_yaw, u_yaw).sum(axis=1).dot(self.Ib_inv.T)  # I_b^-1 sum_i r_i x f_i
        idx = np.arange(3)
        M[:, idx, idx] += self._var_I * tb * tb
        W = np.zeros((n, SUB_DIM, SUB_DIM))
        W[:, 0:3, 0:3] = np.matmul(np.matmul(self._dt_Ib_inv, M), self._dt_Ib_inv.T)
        F = u_yaw.sum(axis=1)  # (N, 3)
        W[:, 3:6, 3:6] = self._var_m_coef * (F[:, :, None] * F[:, None, :])
        W += self.sigma_w
        return W

    def covariances(self, K: np.ndarray, B_sub: np.ndarray, W: np.ndarray, yaw_step: float) -> np.ndarray:
        """(N, 6, 6) ``Sigma_k`` for k = 0..N-1, each in step k's yaw frame.

        ``Sigma_0 = 0`` (``Sigma_w`` with ``ChanceConfig.tighten_first_step``).

        Args:
            K: (N, 12, 6) gains; B_sub: (N, 6, 12) input matrices; W: (N, 6, 6)
                process noise (``process_noise``), all in the steps' yaw frames.
            yaw_step: yaw increment between steps (``wz dt``); the covariance is
                rotated into the next step's frame along with the propagation.
        """
        n = K.shape[0]
        Acl = self._eye6 - np.matmul(B_sub, K)  # (N, 6, 6)
        if yaw_step != 0.0:
            c, s = math.cos(yaw_step), math.sin(yaw_step)
            T = self._T
            T[0, 0] = T[1, 1] = T[3, 3] = T[4, 4] = c
            T[0, 1] = T[3, 4] = s
            T[1, 0] = T[4, 3] = -s  # blkdiag(Rz(yaw_step)^T, Rz(yaw_step)^T)
            Acl = np.matmul(T, Acl)
            W = np.matmul(np.matmul(T, W), T.T)
        A_l = list(Acl)
        At_l = list(np.swapaxes(Acl, 1, 2))
        W_l = list(W)
        if self.cfg.tighten_first_step:
            s0 = self.sigma_w
            s_k = A_l[0].dot(s0).dot(At_l[0]) + W_l[0]
        else:
            s0 = self._zero6
            s_k = W_l[0]
        out = [s0, s_k]
        for k in range(1, n - 1):
            s_k = A_l[k].dot(s_k).dot(At_l[k])
            s_k += W_l[k]
            out.append(s_k)
        return np.array(out)

    def row_std(self, K: np.ndarray, sigma: np.ndarray, G: np.ndarray) -> np.ndarray:
        """(N, 4, 5) ``sqrt(g_j^T K_k Sigma_k K_k^T g_j)`` per foot and row.

        ``G``: (N, 5, 3) constraint rows expressed in each step's yaw frame.
        """
        n = K.shape[0]
        GK = np.matmul(G[:, None, :, :], K.reshape(n, NUM_LEGS, 3, SUB_DIM))  # (N, 4, 5, 6)
        var = (np.matmul(GK, sigma[:, None, :, :]) * GK).sum(axis=-1)
        return np.sqrt(np.maximum(var, 0.0))

    def tighten(
        self,
        contact_seq: np.ndarray,
        Rz: np.ndarray,
        r: np.ndarray,
        u_prev: np.ndarray,
        yaw_step: float = 0.0,
        r_yaw: np.ndarray | None = None,
        Bw_yaw: np.ndarray | None = None,
    ) -> np.ndarray:
        """Tightening ``t`` (N, 4, 5) for the stance rows (0 for swing feet).

        The propagation runs in each step's yaw frame (where ``Sigma_w``, the LQR
        weights and the nominal footprint are defined); the world-frame constraint
        rows are rotated into it.

        Args:
            contact_seq: (N, 4) bool contact plan.
            Rz: (N, 3, 3) reference-yaw rotations of the steps.
            r: (N, 4, 3) feet relative to the CoM, world.
            u_prev: (N, 4, 3) forces of the previous solution, world.
            yaw_step: yaw increment per step (``wz dt``).
            r_yaw, Bw_yaw: optional precomputed ``Rz^T r`` and ``dt I_b^-1 [r_yaw]x``
                (``srbd.HorizonModel.blocks_with_yaw_frame``).
        """
        n = contact_seq.shape[0]
        if r_yaw is None:
            r_yaw = np.matmul(r, Rz)  # rows R^T r
        if Bw_yaw is None:
            Bw_yaw = np.matmul(self._dt_Ib_inv, skew(r_yaw))
        u_yaw = np.matmul(u_prev, Rz)
        K = self.gains_yaw_frame(contact_seq)
        if self.compiled:
            G_yaw = np.matmul(self.G, Rz)
            t, sigma = chance_kernel.tighten(
                u_yaw, np.ascontiguousarray(Bw_yaw), np.ascontiguousarray(K), self._B_lin, self._dt_Ib_inv,
                self._var_r, self._var_I / (self.dt * self.dt), self._var_m_coef, self.sigma_w,
                float(yaw_step), bool(self.cfg.tighten_first_step), G_yaw,
                self.multipliers[contact_seq.sum(axis=1)], contact_seq.astype(float), self.max_tightening)
            self.last_sigma = sigma
            return t
        B_sub = np.empty((n, SUB_DIM, 3 * NUM_LEGS))
        B_sub[:, 0:3, :] = np.swapaxes(Bw_yaw, 1, 2).reshape(n, 3, 3 * NUM_LEGS)
        B_sub[:, 3:6, :] = self._B_lin
        W = self.process_noise(r_yaw, u_yaw, Bw_yaw)
        sigma = self.covariances(K, B_sub, W, yaw_step)
        self.last_sigma = sigma
        G_yaw = np.matmul(self.G, Rz)  # (N, 5, 3): rows (R^T g)^T
        std = self.row_std(K, sigma, G_yaw)
        t = std
        t *= (self.multipliers[contact_seq.sum(axis=1)][:, None] * contact_seq)[:, :, None]
        np.minimum(t, self.max_tightening, out=t)
        return t
