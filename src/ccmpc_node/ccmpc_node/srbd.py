"""Single-rigid-body dynamics (SRBD): the MPC's linear model and a nonlinear simulator.

State (13) ``x = [rpy, p, omega, v, g_state]``: Z-Y-X Euler angles, CoM position
(world), angular velocity (world), CoM velocity (world) and the constant
``g_state = -g``.  Input (12) ``u = [f_FR, f_FL, f_RR, f_RL]``, world-frame ground
reaction forces.  Continuous dynamics, linearised about the yaw ``psi`` of the
reference (roll = pitch = 0; Di Carlo et al. 2018)::

    d rpy / dt = Rz(psi)^T omega
    d p / dt   = v
    d omega/dt = I_w^-1 sum_i r_i x f_i,   I_w = Rz(psi) I_b Rz(psi)^T
    d v / dt   = sum_i f_i / m + (0, 0, g_state)

with ``r_i`` the foot position relative to the CoM (world).  The neglected terms
are ``omega x I omega`` and the roll/pitch dependence of the Euler-rate map.

Discretisation (``A_c`` is nilpotent: ``A_c^3 = 0``, ``A_c^2 B_c = 0``), so the
zero-order hold is exact with three terms::

    A_d = I + A_c dt + A_c^2 dt^2 / 2,   B_d = B_c dt + A_c B_c dt^2 / 2    ("zoh")
    A_d = I + A_c dt,                    B_d = B_c dt                       ("euler")

The velocity rows of ``A_d``/``B_d`` are the same for both (``dt B_c``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from go2_common.constants import NUM_LEGS
from go2_common.rotations import rotation_matrix_to_rpy

from .config import INPUT_DIM, STATE_DIM
from .rotations import rot_z_batch, skew, so3_exp

# State index slices.
RPY = slice(0, 3)
POS = slice(3, 6)
OMEGA = slice(6, 9)
VEL = slice(9, 12)
G_IDX = 12


def inverse_world_inertia(yaws: np.ndarray, inertia_body: np.ndarray) -> np.ndarray:
    """(N,) yaws -> (N, 3, 3) ``Rz I_b^-1 Rz^T``."""
    Rz = rot_z_batch(np.asarray(yaws, dtype=float))
    Ib_inv = np.linalg.inv(inertia_body)
    return Rz @ Ib_inv @ np.swapaxes(Rz, 1, 2)


def continuous_matrices(
    yaws: np.ndarray, r: np.ndarray, mass: float, inertia_body: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time ``A_c`` (N, 13, 13) and ``B_c`` (N, 13, 12).

    Args:
        yaws: (N,) linearisation yaw per step.
        r: (N, 4, 3) foot positions relative to the CoM, world.
        mass: kg.
        inertia_body: (3, 3) body-frame inertia about the CoM.
    """
    yaws = np.asarray(yaws, dtype=float)
    n = yaws.shape[0]
    Rz = rot_z_batch(yaws)
    A = np.zeros((n, STATE_DIM, STATE_DIM))
    A[:, RPY, OMEGA] = np.swapaxes(Rz, 1, 2)
    A[:, 3, 9] = A[:, 4, 10] = A[:, 5, 11] = 1.0
    A[:, 11, G_IDX] = 1.0
    B = np.zeros((n, STATE_DIM, INPUT_DIM))
    Iw_inv = Rz @ np.linalg.inv(inertia_body) @ np.swapaxes(Rz, 1, 2)
    # (N, 3, 4, 3): I_w^-1 [r_i]x
    B[:, OMEGA, :] = np.einsum("nab,nlbc->nalc", Iw_inv, skew(r)).reshape(n, 3, INPUT_DIM)
    eye_m = np.eye(3) / mass
    for leg in range(NUM_LEGS):
        B[:, VEL, 3 * leg : 3 * leg + 3] = eye_m
    return A, B


def discretize(A_c: np.ndarray, B_c: np.ndarray, dt: float, method: str = "zoh") -> tuple[np.ndarray, np.ndarray]:
    """Discretise batched continuous matrices (see the module docstring)."""
    eye = np.eye(A_c.shape[-1])
    if method == "euler":
        return eye + A_c * dt, B_c * dt
    if method != "zoh":
        raise ValueError(f"unknown discretisation {method!r}")
    A2 = A_c @ A_c
    return eye + A_c * dt + A2 * (0.5 * dt * dt), B_c * dt + (A_c @ B_c) * (0.5 * dt * dt)


class HorizonModel:
    """Fast construction of the discrete model's varying blocks over the horizon.

    Only the blocks that change between solves are produced:

    * ``A_rw``: (N, 3, 3) = ``dt Rz(psi_k)^T`` (rpy <- omega block of ``A_d``);
    * ``B_w``: (N, 3, 12) omega rows of ``B_d`` = ``dt I_w^-1 [r_i]x``;
    * ``B_rpy``: (N, 3, 12) rpy rows of ``B_d`` = ``dt^2/2 Rz^T I_w^-1 [r_i]x``
      (ZOH only; zero for Euler).

    The rest of ``A_d`` is constant (identity, ``dt`` on p <- v, gravity column)
    and so are the p and v rows of ``B_d`` (``dt^2/(2m)``, ``dt/m`` on each
    force component): ``constant_A`` / ``linear_rows``.
    """

    def __init__(self, mass: float, inertia_body: np.ndarray, dt: float, method: str = "zoh"):
        if method not in ("zoh", "euler"):
            raise ValueError(f"unknown discretisation {method!r}")
        self.mass = float(mass)
        self.inertia_body = np.asarray(inertia_body, dtype=float)
        self.Ib_inv = np.linalg.inv(self.inertia_body)
        self.dt = float(dt)
        self.method = method
        self.zoh = method == "zoh"
        self._half_dt2 = 0.5 * self.dt * self.dt if self.zoh else 0.0
        self._dt_Ib_inv = self.dt * self.Ib_inv

    def constant_A(self) -> np.ndarray:
        """(13, 13) ``A_d`` with the rpy <- omega block zeroed (it varies with yaw)."""
        dt = self.dt
        A = np.eye(STATE_DIM)
        A[3, 9] = A[4, 10] = A[5, 11] = dt
        A[11, G_IDX] = dt
        A[5, G_IDX] = self._half_dt2
        return A

    def gravity_column(self) -> np.ndarray:
        """(12,) column of ``A_d`` multiplying ``g_state`` (rows 0..11)."""
        return self.constant_A()[:12, G_IDX].copy()

    def linear_rows(self) -> tuple[float, float]:
        """Coefficients of ``B_d``'s constant rows: (p rows ``dt^2/(2m)``, v rows ``dt/m``)."""
        return self._half_dt2 / self.mass, self.dt / self.mass

    def blocks(self, yaws: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Varying blocks for yaws (N,) and feet r (N, 4, 3) relative to the CoM (world).

        Returns:
            ``(Rz, A_rw, B_w, B_rpy)`` with shapes (N, 3, 3), (N, 3, 3), (N, 3, 12),
            (N, 3, 12) (see the class docstring).
        """
        Rz, A_rw, B_w, B_rpy, _, _ = self.blocks_with_yaw_frame(yaws, r)
        return Rz, A_rw, B_w, B_rpy

    def blocks_with_yaw_frame(self, yaws: np.ndarray, r: np.ndarray):
        """``blocks`` plus the yaw-frame pieces the chance constraints reuse.

        With ``r_y = Rz^T r`` (feet in the yaw frame) ``I_w^-1 [r]x = Rz (I_b^-1 [r_y]x) Rz^T``
        and ``Rz^T I_w^-1 [r]x = (I_b^-1 [r_y]x) Rz^T``.

        Returns:
            ``(Rz, A_rw, B_w, B_rpy, r_yaw (N, 4, 3), Bw_yaw (N, 4, 3, 3))`` with
            ``Bw_yaw = dt I_b^-1 [r_y,i]x`` per foot.
        """
        n = yaws.shape[0]
        Rz = rot_z_batch(yaws)
        RzT = np.swapaxes(Rz, 1, 2)
        r_yaw = np.matmul(r, Rz)  # rows (Rz^T r_i)^T
        Bw_yaw = np.matmul(self._dt_Ib_inv, skew(r_yaw))  # (N, 4, 3, 3)
        RzT4 = RzT[:, None]
        tmp = np.matmul(Bw_yaw, RzT4)  # (N, 4, 3, 3): (dt I_b^-1 [r_y]x) Rz^T
        B_w = np.swapaxes(np.matmul(Rz[:, None], tmp), 1, 2).reshape(n, 3, INPUT_DIM)
        if self.zoh:
            B_rpy = np.swapaxes(tmp, 1, 2).reshape(n, 3, INPUT_DIM)
            B_rpy *= 0.5 * self.dt
        else:
            B_rpy = np.zeros((n, 3, INPUT_DIM))
        return Rz, self.dt * RzT, B_w, B_rpy, r_yaw, Bw_yaw

    def full_matrices(self, yaws: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dense discrete ``A_d`` (N, 13, 13), ``B_d`` (N, 13, 12) (tests / diagnostics)."""
        Rz, A_rw, B_w, B_rpy = self.blocks(yaws, r)
        n = yaws.shape[0]
        A = np.repeat(self.constant_A()[None], n, axis=0)
        A[:, RPY, OMEGA] = A_rw
        B = np.zeros((n, STATE_DIM, INPUT_DIM))
        B[:, RPY] = B_rpy
        B[:, OMEGA] = B_w
        hp, hv = self.linear_rows()
        for leg in range(NUM_LEGS):
            for d in range(3):
                B[:, 3 + d, 3 * leg + d] = hp
                B[:, 9 + d, 3 * leg + d] = hv
        return A, B


@dataclass
class SrbdState:
    """Nonlinear SRBD state (base origin, not CoM).

    Attributes:
        position: (3,) base origin, world.
        R: (3, 3) base orientation (base -> world).
        lin_vel: (3,) base-origin linear velocity, world.
        ang_vel: (3,) angular velocity, world.
    """

    position: np.ndarray
    R: np.ndarray
    lin_vel: np.ndarray
    ang_vel: np.ndarray

    def copy(self) -> "SrbdState":
        return SrbdState(self.position.copy(), self.R.copy(), self.lin_vel.copy(), self.ang_vel.copy())

    @property
    def rpy(self) -> np.ndarray:
        return rotation_matrix_to_rpy(self.R)


class SrbdSimulator:
    """Nonlinear single-rigid-body simulation (for dataset roll-outs and tests).

    Full rigid-body equations about the CoM (including ``omega x I omega``),
    semi-implicit Euler with ``substeps`` per call, rotation updated on SO(3).
    Forces act at given world foot points, held constant over the call.
    The state is expressed at the base origin; the CoM sits at
    ``p + R com_offset_base``.
    """

    def __init__(self, mass: float, inertia_body: np.ndarray, com_offset_base: np.ndarray, gravity: float):
        self.mass = float(mass)
        self.I_b = np.asarray(inertia_body, dtype=float)
        self.I_b_inv = np.linalg.inv(self.I_b)
        self.com = np.asarray(com_offset_base, dtype=float)
        self.g = np.array([0.0, 0.0, -float(gravity)])

    def step(
        self, state: SrbdState, grf: np.ndarray, feet_world: np.ndarray, duration: float, substeps: int = 10
    ) -> SrbdState:
        """Advance ``state`` by ``duration`` with forces ``grf`` (4, 3) at ``feet_world`` (4, 3)."""
        h = duration / substeps
        R = state.R.copy()
        com = state.position + R @ self.com
        v_com = state.lin_vel + np.cross(state.ang_vel, R @ self.com)
        w = state.ang_vel.copy()
        f_tot = grf.sum(axis=0)
        for _ in range(substeps):
            r = feet_world - com
            tau = np.cross(r, grf).sum(axis=0)
            I_w = R @ self.I_b @ R.T
            I_w_inv = R @ self.I_b_inv @ R.T
            w_dot = I_w_inv @ (tau - np.cross(w, I_w @ w))
            v_com = v_com + h * (f_tot / self.mass + self.g)
            w = w + h * w_dot
            com = com + h * v_com
            R = so3_exp(w * h) @ R
        # Re-orthonormalise.
        u, _, vt = np.linalg.svd(R)
        R = u @ vt
        off = R @ self.com
        return SrbdState(com - off, R, v_com - np.cross(w, off), w)
