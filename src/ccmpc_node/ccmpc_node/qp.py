"""OSQP wrapper with a fixed sparsity pattern, and the MPC's sparse QP layout.

``OsqpQp`` wraps ``osqp.OSQP`` (osqp 1.x): set up once, update data in place
(``q``, ``l``, ``u``, and the values ``Px``/``Ax`` in CSC data order, never the
pattern), warm-started solves, and a ``QpResult`` with a status enum, iteration
count and solve time.  ``solve`` never raises.

``MpcQp`` is the convex MPC as a sparse QP (the "sparse" formulation: states
and inputs are both variables, which keeps the KKT matrix sparse and the
matrices cheap to update; the condensed form would need a dense 120 x 120
Hessian rebuilt and refactorised every solve).  Variables
``z = [x_1 .. x_N, u_0 .. u_{N-1}]`` with ``x_k`` the first 12 SRBD states (the
constant gravity state is folded into the dynamics' right-hand side)::

    min  sum_k (x_k - xr_k)^T Q (x_k - xr_k) + (u_k - ur_k)^T R (u_k - ur_k)
    s.t. x_{k+1} - A_k x_k - B_k u_k = A_k[:, g] g_state   (x_0 given: moved to the rhs)
         l_c <= C u_k <= u_c           (5 rows per foot: friction pyramid, unilateral / f_max)
        [l_b <= (fx, fy) <= u_b]       (optional ``box_rows``, 2 per foot: zero in swing)

``ur_k`` is the static force distribution (``m g / n_stance`` on each stance
foot's fz), or zero for the paper's literal ``|u|_R`` (``weight = 0``).
Without it the finite horizon makes the plan "drop" the robot at the end of
the horizon (forces cost, nothing after step N does) and push up harder now:
+9 % m g in standing with R = 1e-5.

A swing foot's fz row has bounds [0, 0]; with fz = 0 the pyramid rows leave
only fx = fy = 0, so the box rows are redundant and off by default (fewer rows,
fewer iterations); either way swing feet are zero through bounds alone and the
pattern never changes.  Forces are scaled (``force_scale``) inside the QP.

OSQP's cost is ``1/2 z^T P z + q^T z``, so ``P = 2 blkdiag(Q.., R..)`` and
``q = [-2 Q xr; -2 R ur]``.  Only ``A_k``'s yaw block, ``B_k``'s rpy and omega
rows, ``q``, ``l`` and ``u`` change between solves; ``P``, the rest of the
dynamics and the force rows are constant.  The CSC positions of the changing
entries are computed once (``_dyn_pos``/``_dyn_src``), so an update is one
gather/scatter into ``Ax``.
"""

from __future__ import annotations

import enum
import math
import time
from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from go2_common.constants import NUM_LEGS

from .config import QpConfig
from .constraints import ROWS_PER_FOOT, force_bounds, friction_rows
from .errors import QpSetupError, QpUpdateError

NX = 12  # QP state size per step (SRBD state without the gravity state)
NU = 3 * NUM_LEGS


class QpStatus(enum.IntEnum):
    """Outcome of one QP solve."""

    SOLVED = 0
    SOLVED_INACCURATE = 1
    MAX_ITER_REACHED = 2
    TIME_LIMIT_REACHED = 3
    PRIMAL_INFEASIBLE = 4
    DUAL_INFEASIBLE = 5
    NON_FINITE = 6
    ERROR = 7
    UNSOLVED = 8


_OSQP_TO_STATUS = {
    int(osqp.SolverStatus.OSQP_SOLVED): QpStatus.SOLVED,
    int(osqp.SolverStatus.OSQP_SOLVED_INACCURATE): QpStatus.SOLVED_INACCURATE,
    int(osqp.SolverStatus.OSQP_MAX_ITER_REACHED): QpStatus.MAX_ITER_REACHED,
    int(osqp.SolverStatus.OSQP_TIME_LIMIT_REACHED): QpStatus.TIME_LIMIT_REACHED,
    int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE): QpStatus.PRIMAL_INFEASIBLE,
    int(osqp.SolverStatus.OSQP_PRIMAL_INFEASIBLE_INACCURATE): QpStatus.PRIMAL_INFEASIBLE,
    int(osqp.SolverStatus.OSQP_DUAL_INFEASIBLE): QpStatus.DUAL_INFEASIBLE,
    int(osqp.SolverStatus.OSQP_DUAL_INFEASIBLE_INACCURATE): QpStatus.DUAL_INFEASIBLE,
}


@dataclass
class QpResult:
    """Result of ``OsqpQp.solve``.

    Attributes:
        x, y: primal and dual solution (copies; NaN-filled if unavailable).
        status: ``QpStatus``.
        iterations: ADMM iterations.
        solve_time_s: OSQP's solve time (excludes the update/refactorisation).
        run_time_s: OSQP's total time of this call (update + solve).
        wall_time_s: wall-clock time of ``solve()`` in Python.
        prim_res, dual_res: final residuals.
        objective: ``1/2 z^T P z + q^T z``.
    """

    x: np.ndarray
    y: np.ndarray
    status: QpStatus
    iterations: int
    solve_time_s: float
    run_time_s: float
    wall_time_s: float
    prim_res: float
    dual_res: float
    objective: float

    @property
    def solved(self) -> bool:
        return self.status == QpStatus.SOLVED

    def usable(self, max_residual: float) -> bool:
        """Solved, or an inaccurate/early-stopped iterate with a small primal residual."""
        if self.status == QpStatus.SOLVED:
            return True
        if self.status in (QpStatus.SOLVED_INACCURATE, QpStatus.MAX_ITER_REACHED, QpStatus.TIME_LIMIT_REACHED):
            return bool(np.isfinite(self.prim_res) and self.prim_res <= max_residual)
        return False


class OsqpQp:
    """A QP ``min 1/2 z^T P z + q^T z  s.t.  l <= A z <= u`` with a fixed pattern.

    Args:
        P: (n, n) sparse, upper triangle used; its pattern is fixed.
        q: (n,).
        A: (m, n) sparse CSC; its pattern (including explicit zeros) is fixed.
        l, u: (m,) bounds (+-inf allowed).
        settings: OSQP settings (``QpConfig.osqp_settings()``).

    Raises:
        QpSetupError: OSQP rejected the problem.
    """

    def __init__(self, P: sp.spmatrix, q: np.ndarray, A: sp.spmatrix, l: np.ndarray, u: np.ndarray, settings: dict):
        P = sp.triu(sp.csc_matrix(P), format="csc")
        P.sort_indices()
        A = sp.csc_matrix(A)
        A.sort_indices()
        self.n = P.shape[0]
        self.m = A.shape[0]
        self.P_nnz = P.nnz
        self.A_nnz = A.nnz
        self._solver = osqp.OSQP()
        try:
            self._solver.setup(P, np.asarray(q, float), A, np.asarray(l, float), np.asarray(u, float), **settings)
        except Exception as exc:  # OSQP raises ValueError/OSQPException/RuntimeError
            raise QpSetupError(f"OSQP setup failed: {exc}") from exc
        # The compiled solver object (osqp's private ``_solver``, osqp pinned to 1.1.x in
        # requirements/base.lock): its update/solve calls skip the Python wrapper's
        # per-call bookkeeping (derivative cache, namespaces), ~40 us per MPC cycle.  Where
        # it is missing (another osqp version), the public API stands in, with the same
        # results (tests/unit/ccmpc_node/test_qp.py checks both).
        ext = getattr(self._solver, "_solver", None)
        self._ext = ext if _has_ext_api(ext) else _PublicOsqp(self._solver)
        self._infty = float(self._solver.constant("OSQP_INFTY"))
        #: OSQP's infinity (bounds beyond it are treated as infinite).
        self.infinity = self._infty
        self._nan_x = np.full(self.n, np.nan)
        self._nan_y = np.full(self.m, np.nan)

    def update(
        self,
        q: np.ndarray | None = None,
        l: np.ndarray | None = None,
        u: np.ndarray | None = None,
        Px: np.ndarray | None = None,
        Ax: np.ndarray | None = None,
        clip: bool = True,
    ) -> None:
        """Update vectors and/or matrix values in place (CSC data order).

        ``clip``: clip ``l``/``u`` to +-``infinity`` (OSQP's infinity); pass False if
        the caller already did.

        Raises:
            QpUpdateError: wrong sizes, non-finite matrix values or OSQP refusal.
        """
        try:
            if clip and l is not None:
                l = np.maximum(l, -self._infty)
            if clip and u is not None:
                u = np.minimum(u, self._infty)
            if q is not None or l is not None or u is not None:
                if self._ext.update_data_vec(q=q, l=l, u=u) != 0:
                    raise QpUpdateError("OSQP rejected the vector update (l > u or bad sizes)")
            if Px is not None or Ax is not None:
                if Px is not None and Px.shape != (self.P_nnz,):
                    raise QpUpdateError(f"Px must have {self.P_nnz} values, got {Px.shape}")
                if Ax is not None and Ax.shape != (self.A_nnz,):
                    raise QpUpdateError(f"Ax must have {self.A_nnz} values, got {Ax.shape}")
                if self._ext.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None) != 0:
                    raise QpUpdateError("OSQP rejected the matrix update")
        except QpUpdateError:
            raise
        except Exception as exc:
            raise QpUpdateError(f"OSQP update failed: {exc}") from exc

    def warm_start(self, x: np.ndarray | None = None, y: np.ndarray | None = None) -> None:
        self._ext.warm_start(x, y)

    def solve(self) -> QpResult:
        """Solve from the current warm start; never raises."""
        t0 = time.perf_counter()
        try:
            self._ext.solve()
            info = self._ext.info
            sol = self._ext.solution
            x = np.array(sol.x, dtype=float)
            y = np.array(sol.y, dtype=float)
            status = _OSQP_TO_STATUS.get(int(info.status_val), QpStatus.UNSOLVED)
            if status in (QpStatus.SOLVED, QpStatus.SOLVED_INACCURATE, QpStatus.MAX_ITER_REACHED,
                          QpStatus.TIME_LIMIT_REACHED) and not np.all(np.isfinite(x)):
                status = QpStatus.NON_FINITE
            return QpResult(
                x=x,
                y=y,
                status=status,
                iterations=int(info.iter),
                solve_time_s=float(info.solve_time),
                run_time_s=float(info.run_time),
                wall_time_s=time.perf_counter() - t0,
                prim_res=float(info.prim_res),
                dual_res=float(info.dual_res),
                objective=float(info.obj_val),
            )
        except Exception:  # pragma: no cover - defensive: OSQP internals
            return QpResult(
                x=self._nan_x.copy(),
                y=self._nan_y.copy(),
                status=QpStatus.ERROR,
                iterations=0,
                solve_time_s=0.0,
                run_time_s=0.0,
                wall_time_s=time.perf_counter() - t0,
                prim_res=float("nan"),
                dual_res=float("nan"),
                objective=float("nan"),
            )


_EXT_METHODS = ("update_data_vec", "update_data_mat", "warm_start", "solve")


def _has_ext_api(ext) -> bool:
    """Whether ``ext`` is osqp 1.x's compiled solver object (the calls ``OsqpSolver`` makes)."""
    return ext is not None and all(callable(getattr(ext, name, None)) for name in _EXT_METHODS)


class _PublicOsqp:
    """osqp's public ``OSQP`` API behind the compiled object's calls (see ``OsqpSolver``)."""

    def __init__(self, solver) -> None:
        self._solver = solver
        self._result = None

    def update_data_vec(self, q=None, l=None, u=None) -> int:  # noqa: E741
        self._solver.update(**{k: v for k, v in (("q", q), ("l", l), ("u", u)) if v is not None})
        return 0

    def update_data_mat(self, P_x=None, P_i=None, A_x=None, A_i=None) -> int:  # noqa: N803
        self._solver.update(**{k: v for k, v in (("Px", P_x), ("Ax", A_x)) if v is not None})
        return 0

    def warm_start(self, x=None, y=None) -> None:
        self._solver.warm_start(**{k: v for k, v in (("x", x), ("y", y)) if v is not None})

    def solve(self) -> None:
        self._result = self._solver.solve(raise_error=False)

    @property
    def info(self):
        return self._result.info

    @property
    def solution(self):
        return self._result


class _ConstraintPattern:
    """Entries (row, column) of the constraint matrix and the source of each value: a
    constant, or an index into the per-solve source vector (``MpcQp.set_problem``) times
    a sign (-1 for a constant)."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.const: list[np.ndarray] = []
        self.src: list[np.ndarray] = []
        self.sign: list[np.ndarray] = []

    def add(self, r, c, value=0.0, s=-1, sg=1.0) -> None:
        r = np.atleast_1d(np.asarray(r, dtype=np.int64))
        c = np.atleast_1d(np.asarray(c, dtype=np.int64))
        self.rows.append(r)
        self.cols.append(c)
        self.const.append(np.broadcast_to(np.asarray(value, float), r.shape).copy())
        self.src.append(np.broadcast_to(np.asarray(s, np.int64), r.shape).copy())
        self.sign.append(np.broadcast_to(np.asarray(sg, float), r.shape).copy())

    def arrays(self) -> tuple[np.ndarray, ...]:
        """(rows, cols, constants, sources, signs), one entry each."""
        return tuple(np.concatenate(x) for x in (self.rows, self.cols, self.const, self.src, self.sign))


class MpcQp:
    """The sparse MPC QP (see the module docstring) with precomputed index maps.

    Args:
        horizon: N.
        dt: MPC step, s.
        state_weights: (13,) diagonal of Q (the gravity entry is ignored).
        force_weight: R = force_weight I.
        mu: friction-pyramid coefficient (constant rows of the constraint matrix).
        mass: kg (the constant p and v rows of ``B_d``).
        f_min, f_max: normal-force bounds of a stance foot, N.
        weight: ``m g``, N.  If > 0 the force cost is ``|u_k - u_ref,k|^2_R`` with
            ``u_ref,k`` the static distribution (``weight / n_stance`` on each stance
            foot's fz at step k); 0 gives the plain ``|u_k|^2_R``.
        zoh: True if ``B_d`` has rpy/p rows (zero-order hold), False for Euler.
        qp_cfg: OSQP settings.
        force_scale: the QP's force variables are ``u / force_scale`` (N), which
            brings them to O(1) like the states and conditions the problem far
            better than OSQP's own equilibration alone (fewer iterations); the
            interface (``set_problem`` bounds, ``unpack``) stays in newtons.
    """

    def __init__(
        self,
        horizon: int,
        dt: float,
        state_weights: np.ndarray,
        force_weight: float,
        mu: float,
        mass: float,
        zoh: bool,
        qp_cfg: QpConfig,
        f_min: float = 0.0,
        f_max: float = 150.0,
        force_scale: float = 100.0,
        box_rows: bool = True,
        weight: float = 0.0,
    ):
        N = self.N = int(horizon)
        self.force_scale = s_f = float(force_scale)
        self.dt = float(dt)
        self.zoh = bool(zoh)
        self.n_x = N * NX
        self.n = N * (NX + NU)
        self.m_dyn = N * NX
        self.m_c = N * NUM_LEGS * ROWS_PER_FOOT
        self.box_rows = bool(box_rows)
        self.m_box = N * NUM_LEGS * 2 if self.box_rows else 0
        self.m = self.m_dyn + self.m_c + self.m_box
        self.Qd = np.asarray(state_weights, dtype=float)[:NX].copy()
        self.r = float(force_weight)

        # ---------------- cost: P diagonal, constant.
        p_diag = np.concatenate([np.tile(2.0 * self.Qd, N), np.full(N * NU, 2.0 * self.r * s_f * s_f)])
        P = sp.diags(p_diag, format="csc")
        self._q = np.zeros(self.n)
        self._m2Q = -2.0 * self.Qd

        # ---------------- constraint pattern: which entries exist, and where each value comes from.
        # Source vector layout: [A_rw (N, 3, 3), B_w (N, 3, 12), B_rpy (N, 3, 12)], flat.
        self._src_A = 0
        self._src_Bw = N * 9
        self._src_Brpy = N * 9 + N * 3 * NU
        self._src_len = N * 9 + 2 * N * 3 * NU
        pattern = _ConstraintPattern()
        self._add_dynamics(pattern, mass)
        self._add_friction(pattern, mu)
        nnz = self._index_maps(pattern)

        # Initial values: identity yaw block and a nominal B (values only).
        A0 = sp.csc_matrix((self._Ax.copy(), self._A_indices, self._A_indptr), shape=(self.m, self.n))
        self._l = np.zeros(self.m)
        self._u = np.zeros(self.m)
        self._u[self.m_dyn : self.m_dyn + self.m_c] = np.inf
        self.solver = OsqpQp(P, self._q, A0, self._l, self._u, qp_cfg.osqp_settings())
        self.A_nnz = nnz
        self.f_min = float(f_min)
        self.f_max = float(f_max)
        self.weight = float(weight)
        self._bound_cache: dict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._g_rhs = np.tile(np.array([0, 0, 0, 0, 0, 0.5 * self.dt * self.dt if self.zoh else 0.0,
                                        0, 0, 0, 0, 0, self.dt]), N)
        self._q_x = self._q[: self.n_x].reshape(N, NX)
        # A constant force F (world, N) at the CoM adds E F to every step: p rows
        # dt^2 / (2 m) (ZOH only), v rows dt / m, the way gravity enters.
        self._force_rhs = np.zeros((NX, 3))
        self._force_rhs[3:6] = np.eye(3) * (0.5 * self.dt * self.dt / mass if self.zoh else 0.0)
        self._force_rhs[9:12] = np.eye(3) * (self.dt / mass)

    def _add_dynamics(self, pattern: "_ConstraintPattern", mass: float) -> None:
        """Rows of ``x_{k+1} = A_k x_k + B_k u_k + g``: identities, the constant dt and dt/m
        blocks, and the per-solve entries (A's rpy <- omega block, B's omega and rpy rows)."""
        N, s_f, add = self.N, self.force_scale, pattern.add
        hp = 0.5 * self.dt * self.dt / mass if self.zoh else 0.0
        hv = self.dt / mass
        ident12 = np.arange(NX)
        rw_entries = [(0, 0), (0, 1), (1, 0), (1, 1), (2, 2)]
        cidx = np.arange(NU)
        for k in range(N):
            r0 = k * NX
            xk1 = k * NX  # column block of x_{k+1}
            add(r0 + ident12, xk1 + ident12, 1.0)
            if k >= 1:
                xk = (k - 1) * NX  # column block of x_k
                add(r0 + ident12, xk + ident12, -1.0)
                add(r0 + np.array([3, 4, 5]), xk + np.array([9, 10, 11]), -self.dt)
                for a, b in rw_entries:
                    add(r0 + a, xk + 6 + b, 0.0, self._src_A + k * 9 + 3 * a + b, -1.0)
            uk = self.n_x + k * NU
            for a in range(3):
                # omega rows (varying, dense).
                add(np.full(NU, r0 + 6 + a), uk + cidx, 0.0, self._src_Bw + (k * 3 + a) * NU + cidx, -1.0)
                if self.zoh:
                    # rpy rows (varying, dense).
                    add(np.full(NU, r0 + a), uk + cidx, 0.0, self._src_Brpy + (k * 3 + a) * NU + cidx, -1.0)
                # v rows and (ZOH) p rows: constant dt/m, dt^2/(2m) on force component a.
                legs = np.arange(NUM_LEGS) * 3 + a
                add(np.full(NUM_LEGS, r0 + 9 + a), uk + legs, -hv * s_f)
                if self.zoh:
                    add(np.full(NUM_LEGS, r0 + 3 + a), uk + legs, -hp * s_f)

    def _add_friction(self, pattern: "_ConstraintPattern", mu: float) -> None:
        """The friction-pyramid rows of each foot and step (constant), and the box rows."""
        G = friction_rows(mu)
        for k in range(self.N):
            uk = self.n_x + k * NU
            for leg in range(NUM_LEGS):
                rc = self.m_dyn + (k * NUM_LEGS + leg) * ROWS_PER_FOOT
                for j in range(ROWS_PER_FOOT):
                    for c in range(3):
                        if G[j, c] != 0.0:
                            pattern.add(rc + j, uk + 3 * leg + c, G[j, c])
                if self.box_rows:
                    rb = self.m_dyn + self.m_c + (k * NUM_LEGS + leg) * 2
                    pattern.add(rb, uk + 3 * leg, 1.0)
                    pattern.add(rb + 1, uk + 3 * leg + 1, 1.0)

    def _index_maps(self, pattern: "_ConstraintPattern") -> int:
        """The CSC structure of A and the maps that write a solve's values into it in place
        (``set_problem``); returns the number of entries."""
        rows_a, cols_a, const_a, src_a, sign_a = pattern.arrays()
        nnz = rows_a.shape[0]
        tag = sp.coo_matrix((np.arange(1, nnz + 1, dtype=float), (rows_a, cols_a)), shape=(self.m, self.n)).tocsc()
        tag.sort_indices()
        if tag.nnz != nnz:
            raise QpSetupError("duplicate entries in the MPC constraint pattern")
        perm = tag.data.astype(np.int64) - 1  # CSC position -> entry index
        self._A_indices = tag.indices.copy()
        self._A_indptr = tag.indptr.copy()
        self._Ax_const = const_a[perm]
        dyn = src_a[perm] >= 0
        self._dyn_pos = np.nonzero(dyn)[0]
        self._dyn_src = src_a[perm][dyn]
        # B entries multiply scaled forces: fold the scale into their sign factor.
        is_b = src_a[perm][dyn] >= self._src_Bw
        self._dyn_sign = sign_a[perm][dyn] * np.where(is_b, self.force_scale, 1.0)
        self._Ax = self._Ax_const.copy()
        self._srcbuf = np.zeros(self._src_len)
        return nnz

    # ----------------------------------------------------------------- access
    def constraint_matrix(self) -> sp.csc_matrix:
        """Current constraint matrix (for tests / diagnostics)."""
        return sp.csc_matrix((self._Ax.copy(), self._A_indices, self._A_indptr), shape=(self.m, self.n))

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        return self._l.copy(), self._u.copy()

    def unpack(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """z -> (states (N, 12) for steps 1..N, forces (N, 4, 3) for steps 0..N-1)."""
        X = z[: self.n_x].reshape(self.N, NX)
        U = z[self.n_x :].reshape(self.N, NUM_LEGS, 3) * self.force_scale
        return X, U

    # ----------------------------------------------------------------- update
    def _bound_pattern(self, contact_seq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Cached data of a contact plan: (l, u) of the force rows (scaled units), the
        (N*4*5,) stance mask times ``1/force_scale`` for adding the tightening, and
        the force part of ``q`` (force reference)."""
        key = contact_seq.tobytes()
        hit = self._bound_cache.get(key)
        if hit is None:
            l_c, u_c, l_b, u_b = force_bounds(contact_seq, None, self.f_min, self.f_max)
            inv_s = 1.0 / self.force_scale
            inf = self.solver.infinity
            parts_l = [l_c.reshape(-1) * inv_s]
            parts_u = [u_c.reshape(-1) * inv_s]
            if self.box_rows:
                parts_l.append(l_b.reshape(-1) * inv_s)
                parts_u.append(u_b.reshape(-1) * inv_s)
            uf = np.clip(np.concatenate(parts_u), -inf, inf)
            lf = np.minimum(np.clip(np.concatenate(parts_l), -inf, inf), uf)
            mask = np.repeat(contact_seq.reshape(-1).astype(float), ROWS_PER_FOOT) * inv_s
            # Linear cost term of the force reference (scaled variables u / s):
            # R s^2 |u/s - u_ref/s|^2 -> q = -2 R s u_ref.
            n_st = contact_seq.sum(axis=1, keepdims=True)
            u_ref = np.zeros((self.N, NUM_LEGS, 3))
            u_ref[:, :, 2] = np.where(contact_seq, self.weight / np.maximum(n_st, 1), 0.0)
            q_u = (-2.0 * self.r * self.force_scale) * u_ref.reshape(-1)
            if len(self._bound_cache) >= 256:
                self._bound_cache.clear()
            hit = self._bound_cache[key] = (lf, uf, mask, q_u)
        return hit

    def set_problem(
        self,
        A_rw: np.ndarray,
        B_w: np.ndarray,
        B_rpy: np.ndarray,
        x0: np.ndarray,
        x_ref: np.ndarray,
        g_state: float,
        contact_seq: np.ndarray,
        tightening: np.ndarray | None,
        external_force: np.ndarray | None = None,
    ) -> None:
        """Write one solve's data into OSQP (values only).

        Args:
            A_rw: (N, 3, 3) rpy <- omega blocks of ``A_d``.
            B_w, B_rpy: (N, 3, 12) omega and rpy rows of ``B_d`` (``srbd.HorizonModel``).
            x0: (12,) current state (without the gravity state).
            x_ref: (N, 12) references for steps 1..N.
            g_state: the gravity state value (-g).
            contact_seq: (N, 4) bool contact plan.
            tightening: (N, 4, 5) chance-constraint tightening (N), or None.
            external_force: (3,) constant force on the CoM over the horizon, world, N
                (``disturbance.ExternalForceObserver``), or None.

        Raises:
            QpUpdateError: non-finite data (nothing is written then).
        """
        buf = self._srcbuf
        buf[: self._src_Bw] = A_rw.reshape(-1)
        buf[self._src_Bw : self._src_Brpy] = B_w.reshape(-1)
        buf[self._src_Brpy :] = B_rpy.reshape(-1)
        Ax = self._Ax
        Ax[self._dyn_pos] = self._dyn_sign * buf[self._dyn_src]
        l = self._l
        u = self._u
        md, mc = self.m_dyn, self.m_dyn + self.m_c
        # Dynamics rhs: gravity on every step, plus A_0 x_0 on the first.
        rhs = l[:md]
        rhs[:] = self._g_rhs * g_state
        rhs[:NX] += x0
        rhs[0:3] += A_rw[0] @ x0[6:9]
        rhs[3:6] += self.dt * x0[9:12]
        if external_force is not None:
            rhs.reshape(self.N, NX)[:] += self._force_rhs @ np.asarray(external_force, dtype=float)
        u[:md] = rhs
        lf, uf, mask, q_u = self._bound_pattern(contact_seq)
        self._q[self.n_x :] = q_u
        if tightening is None:
            l[md:] = lf
        else:
            np.multiply(tightening.reshape(-1), mask, out=l[md:mc])
            l[md:mc] += lf[: mc - md]
            # A tightened fz lower bound above f_max is clipped (l <= u keeps the
            # data valid for OSQP); a tightening the pyramid cannot meet makes the
            # problem primal infeasible, which OSQP reports.
            np.minimum(l[md:mc], uf[: mc - md], out=l[md:mc])
            l[mc:] = lf[mc - md :]
        u[md:] = uf
        q = self._q
        np.multiply(x_ref, self._m2Q, out=self._q_x)
        if not math.isfinite(float(Ax.sum()) + float(self._q_x.sum()) + float(rhs.sum())
                             + float(l[md:mc].sum())):
            raise QpUpdateError("non-finite QP data")
        self.solver.update(q=q, l=l, u=u, Ax=Ax, clip=False)

    def solve(self) -> QpResult:
        return self.solver.solve()
