"""The CCMPC reference dataset as the training environment reads it (vectorised lookups).

The dataset (``ccmpc_node.dataset``, schema there) holds, for every command of
the grid, one gait cycle of ``S`` steps of ``dt`` = 0.02 s, the policy step.  The
environment keeps, per env, the command index ``c`` and the integer phase step
``k`` (gait time ``k dt`` mod the cycle); ``ReferenceTable.lookup(c, k)`` returns
the reference of those envs.

``synthetic_reference_arrays`` makes a small dataset in the same schema without
the MPC (a plain trot: diagonal legs in stance, static weight support through
``-J^T f``).  It is for unit tests and benchmarks only; training uses the real
file (``data/reference_dataset.npz``, ``scripts/make_reference_dataset.py``).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from go2_common import constants as C
from go2_common import leg_kinematics

#: The dataset fields the environment uses.
_USED = ("tau_ff", "q_ref", "dq_ref", "contact", "phase_time_left", "base_rpy", "base_lin_vel_body",
         "base_ang_vel_body")


@dataclasses.dataclass
class ReferenceBatch:
    """Reference of B envs at their (command, phase step); shapes (B, ...), float64."""

    tau_ff: np.ndarray  #: (B, 12) N m
    q_ref: np.ndarray  #: (B, 12) rad
    dq_ref: np.ndarray  #: (B, 12) rad/s
    contact: np.ndarray  #: (B, 4) 1 stance / 0 swing
    phase_time_left: np.ndarray  #: (B, 4) s
    roll_pitch: np.ndarray  #: (B, 2) rad
    lin_vel_body: np.ndarray  #: (B, 3) m/s
    ang_vel_body: np.ndarray  #: (B, 3) rad/s


class ReferenceTable:
    """Vectorised view of a ``ccmpc_node.dataset.ReferenceDataset`` (or of its arrays)."""

    def __init__(self, dataset) -> None:
        arrays = dataset.arrays
        self.commands = np.asarray(dataset.commands, dtype=np.float64)
        self.dt = float(dataset.dt)
        self.cycle_time = float(dataset.cycle_time)
        self.steps_per_cycle = int(dataset.steps_per_cycle)
        self.num_commands = int(dataset.num_commands)
        self.grid = (np.asarray(dataset.grid_vx), np.asarray(dataset.grid_vy), np.asarray(dataset.grid_wz))
        self.meta = dict(getattr(dataset, "meta", {}) or {})
        self._a = {name: np.ascontiguousarray(arrays[name], dtype=np.float64) for name in _USED}
        self._a["roll_pitch"] = np.ascontiguousarray(self._a.pop("base_rpy")[..., :2])
        self._dataset = dataset

    @classmethod
    def load(cls, path: str | Path) -> "ReferenceTable":
        from ccmpc_node.dataset import ReferenceDataset  # noqa: PLC0415 (MPC stack only when loading a file)

        return cls(ReferenceDataset.load(path))

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> "ReferenceTable":
        from ccmpc_node.dataset import ReferenceDataset  # noqa: PLC0415

        return cls(ReferenceDataset(arrays))

    @property
    def command_range(self) -> tuple[tuple[float, float], ...]:
        """((vx min, max), (vy min, max), (wz min, max)) of the grid."""
        return tuple((float(g.min()), float(g.max())) for g in self.grid)

    def command_index(self, commands: np.ndarray) -> np.ndarray:
        """Nearest grid command index of (B, 3) commands."""
        return np.asarray(self._dataset.command_index(np.asarray(commands, dtype=float)))

    def lookup(self, command_index: np.ndarray, step: np.ndarray) -> ReferenceBatch:
        """Reference at integer phase ``step`` (taken mod the cycle) of command ``command_index``."""
        c = np.asarray(command_index, dtype=np.int64)
        k = np.asarray(step, dtype=np.int64) % self.steps_per_cycle
        a = self._a
        return ReferenceBatch(
            tau_ff=a["tau_ff"][c, k], q_ref=a["q_ref"][c, k], dq_ref=a["dq_ref"][c, k],
            contact=a["contact"][c, k],
            phase_time_left=a["phase_time_left"][c, k], roll_pitch=a["roll_pitch"][c, k],
            lin_vel_body=a["base_lin_vel_body"][c, k], ang_vel_body=a["base_ang_vel_body"][c, k])


def dataset_fingerprint(path: str | Path | None) -> str:
    """sha256 of a dataset file ("synthetic" for in-memory data)."""
    if path is None:
        return "synthetic"
    from ccmpc_node.dataset import sha256_file  # noqa: PLC0415

    return sha256_file(path)


def synthetic_reference_arrays(
    grid_vx=(-0.5, 0.0, 0.5, 1.0), grid_vy=(-0.5, 0.0, 0.5), grid_wz=(-1.0, 0.0, 1.0),
    dt: float = 0.02, cycle_time: float = 0.4, swing_height_rad: float = 0.35,
    mass_kg: float = 15.2,
) -> dict[str, np.ndarray]:
    """A trot reference in the dataset schema (tests and benchmarks only; see the module docstring).

    FR + RL stance in the first half cycle, FL + RR in the second; swing legs
    bend thigh and calf by a half sine; stance legs carry the weight equally
    (``tau_ff = -J^T f`` at ``q_ref``, f vertical); base velocity = the command.
    """
    gx, gy, gw = (np.asarray(g, dtype=float) for g in (grid_vx, grid_vy, grid_wz))
    cmds = np.stack(np.meshgrid(gx, gy, gw, indexing="ij"), axis=-1).reshape(-1, 3)
    n_cmd = cmds.shape[0]
    steps = int(round(cycle_time / dt))
    half = steps // 2
    t = np.arange(steps) * dt
    contact = np.zeros((steps, 4), dtype=np.uint8)
    contact[:half, [0, 3]] = 1
    contact[half:, [1, 2]] = 1
    k_in_phase = np.arange(steps) % half
    ptl = np.repeat(((half - k_in_phase) * dt)[:, None], 4, axis=1).astype(np.float32)
    q_ref = np.tile(C.DEFAULT_JOINT_POSITIONS, (steps, 1))
    bend = swing_height_rad * np.sin(np.pi * (k_in_phase + 0.5) / half)
    for leg in range(4):
        swing = contact[:, leg] == 0
        q_ref[swing, 3 * leg + 1] += bend[swing]
        q_ref[swing, 3 * leg + 2] -= 2.0 * bend[swing]
    jac = leg_kinematics.foot_jacobians_base(q_ref)  # (S, 4, 3, 3)
    f = np.zeros((steps, 4, 3))
    f[..., 2] = contact * (mass_kg * C.GRAVITY / 2.0)
    tau = -np.einsum("slij,sli->slj", jac, f).reshape(steps, 12)
    arrays: dict[str, np.ndarray] = {
        "commands": cmds, "grid_vx": gx, "grid_vy": gy, "grid_wz": gw, "time": t,
        "dt": np.float64(dt), "cycle_time": np.float64(cycle_time),
        "tau_ff": np.broadcast_to(tau, (n_cmd, steps, 12)).astype(np.float32),
        "grf": np.broadcast_to(f.reshape(steps, 12), (n_cmd, steps, 12)).astype(np.float32),
        "q_ref": np.broadcast_to(q_ref, (n_cmd, steps, 12)).astype(np.float32),
        "dq_ref": np.zeros((n_cmd, steps, 12), np.float32),
        "contact": np.broadcast_to(contact, (n_cmd, steps, 4)).astype(np.uint8),
        "phase_time_left": np.broadcast_to(ptl, (n_cmd, steps, 4)).astype(np.float32),
        "foot_pos_ref": np.zeros((n_cmd, steps, 4, 3), np.float32),
        "base_pos": np.zeros((n_cmd, steps, 3), np.float32),
        "base_rpy": np.zeros((n_cmd, steps, 3), np.float32),
        "base_lin_vel_world": np.zeros((n_cmd, steps, 3), np.float32),
        "base_lin_vel_body": np.repeat(cmds[:, None, :], steps, axis=1).astype(np.float32),
        "base_ang_vel_world": np.zeros((n_cmd, steps, 3), np.float32),
        "base_ang_vel_body": np.zeros((n_cmd, steps, 3), np.float32),
        "status": np.zeros((n_cmd, steps), np.int8),
        "meta": np.array(json.dumps({"generator": "policy_node.reference.synthetic_reference_arrays"})),
    }
    arrays["base_lin_vel_body"][..., 2] = 0.0
    arrays["base_ang_vel_body"][..., 2] = cmds[:, None, 2]
    arrays["base_rpy"][..., 2] = cmds[:, None, 2] * t[None, :]
    return arrays
