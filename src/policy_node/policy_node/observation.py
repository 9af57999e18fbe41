"""THE observation of the policy: one builder shared by training (batched) and the node.

Layout (65 values, float32; the paper's order), joint arrays in Unitree motor
order FR, FL, RR, RL x (hip, thigh, calf), leg arrays in leg order::

    name                 size  value                                           scale
    base_ang_vel           3   base angular velocity, body frame, rad/s        0.25
    projected_gravity      3   R^T (0, 0, -1) (upright: (0, 0, -1))            1
    command                3   vx, vy (m/s, body), wz (rad/s)                  (2, 2, 0.25)
    joint_pos             12   q - q_default, rad                              1
    joint_vel             12   dq, rad/s                                       0.05
    previous_action       12   the policy's previous raw output (see action.py) 1
    ref_joint_pos         12   q_ref - q_default (MPC / dataset), rad          1
    ref_contact            4   reference contact, 1 stance / 0 swing           1
    phase_time_left        4   time left in each leg's stance/swing phase, s   5 (= 1 / 0.2 s)

Scales: legged_gym's ``obs_scales`` (ang_vel 0.25, dof_pos 1, dof_vel 0.05,
commands (lin_vel 2, lin_vel 2, ang_vel 0.25)); the reference joint positions are
taken relative to the default pose like ``joint_pos``, so the two are directly
comparable; the phase time left is scaled by 1 / (half gait cycle 0.2 s) into
[0, 1].  After scaling every value is clipped to +-``clip`` (legged_gym's
``clip_observations`` 100).

Orientation input: the IMU / base quaternion **w, x, y, z** (world <- base); the
Go2 IMU frame is aligned with the base frame, so the gyroscope gives the base
angular velocity in the body frame (as ``qvel[3:6]`` of MuJoCo's free joint).

``build_observation_batch`` is the implementation (numpy, ``(B, ...)`` inputs);
``build_observation`` is the same code on a batch of one.  The scales travel with
an exported policy (``ObservationConfig`` in its metadata), so the node builds
exactly the observation the policy was trained on.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from go2_common import constants as C

OBS_DIM = 65

#: Block names and sizes, in order.
_BLOCKS = (("base_ang_vel", 3), ("projected_gravity", 3), ("command", 3), ("joint_pos", 12),
           ("joint_vel", 12), ("previous_action", 12), ("ref_joint_pos", 12), ("ref_contact", 4),
           ("phase_time_left", 4))


def _layout() -> tuple[tuple[str, slice], ...]:
    starts = np.cumsum([0] + [n for _, n in _BLOCKS])
    assert starts[-1] == OBS_DIM
    return tuple((name, slice(int(a), int(b))) for (name, _), a, b in zip(_BLOCKS, starts[:-1], starts[1:]))


#: (name, slice) of each block of the observation vector, in order.
OBSERVATION_LAYOUT: tuple[tuple[str, slice], ...] = _layout()
#: name -> slice.
OBS_SLICES: dict[str, slice] = dict(OBSERVATION_LAYOUT)


@dataclasses.dataclass
class ObservationConfig:
    """Observation scales (see the module docstring); stored with every exported policy."""

    ang_vel_scale: float = 0.25
    gravity_scale: float = 1.0
    command_scale: tuple[float, float, float] = (2.0, 2.0, 0.25)
    joint_pos_scale: float = 1.0
    joint_vel_scale: float = 0.05
    action_scale: float = 1.0
    ref_joint_pos_scale: float = 1.0
    contact_scale: float = 1.0
    phase_time_scale: float = 5.0
    clip: float = 100.0

    def __post_init__(self) -> None:
        if len(self.command_scale) != 3:
            raise ValueError("command_scale needs 3 values")
        if not self.clip > 0:
            raise ValueError("clip must be > 0")


def projected_gravity_batch(quat_wxyz: np.ndarray) -> np.ndarray:
    """``R^T (0, 0, -1)`` of (B, 4) quaternions w, x, y, z (normalised here) -> (B, 3).

    Same formula as ``go2_common.rotations.projected_gravity`` (minus the third row
    of R), vectorised.
    """
    q = np.asarray(quat_wxyz, dtype=np.float64)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    n2 = w * w + x * x + y * y + z * z
    n2 = np.where(n2 > 1e-18, n2, 1.0)
    return np.stack([-2.0 * (x * z - w * y) / n2,
                     -2.0 * (y * z + w * x) / n2,
                     -1.0 + 2.0 * (x * x + y * y) / n2], axis=1)


def build_observation_batch(
    base_ang_vel: np.ndarray,
    quat_wxyz: np.ndarray,
    command: np.ndarray,
    joint_pos: np.ndarray,
    joint_vel: np.ndarray,
    previous_action: np.ndarray,
    ref_joint_pos: np.ndarray,
    ref_contact: np.ndarray,
    phase_time_left: np.ndarray,
    config: ObservationConfig | None = None,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """The (B, 65) float32 observations of B robots (see the module docstring).

    Args:
        base_ang_vel: (B, 3) body-frame angular velocity, rad/s.
        quat_wxyz: (B, 4) base orientation w, x, y, z (world <- base).
        command: (B, 3) vx, vy (m/s), wz (rad/s).
        joint_pos, joint_vel: (B, 12) rad, rad/s.
        previous_action: (B, 12) the policy's previous raw output.
        ref_joint_pos: (B, 12) reference joint positions, rad (absolute).
        ref_contact: (B, 4) 1 stance / 0 swing.
        phase_time_left: (B, 4) s.
        config: scales (default ``ObservationConfig()``).
        out: optional (B, 65) float32 array to write into.
    """
    cfg = config or ObservationConfig()
    b = np.asarray(joint_pos).shape[0]
    if out is None:
        out = np.empty((b, OBS_DIM), dtype=np.float32)
    s = OBS_SLICES
    out[:, s["base_ang_vel"]] = np.asarray(base_ang_vel) * cfg.ang_vel_scale
    out[:, s["projected_gravity"]] = projected_gravity_batch(quat_wxyz) * cfg.gravity_scale
    out[:, s["command"]] = np.asarray(command) * np.asarray(cfg.command_scale)
    out[:, s["joint_pos"]] = (np.asarray(joint_pos) - C.DEFAULT_JOINT_POSITIONS) * cfg.joint_pos_scale
    out[:, s["joint_vel"]] = np.asarray(joint_vel) * cfg.joint_vel_scale
    out[:, s["previous_action"]] = np.asarray(previous_action) * cfg.action_scale
    out[:, s["ref_joint_pos"]] = (np.asarray(ref_joint_pos) - C.DEFAULT_JOINT_POSITIONS) * cfg.ref_joint_pos_scale
    out[:, s["ref_contact"]] = np.asarray(ref_contact) * cfg.contact_scale
    out[:, s["phase_time_left"]] = np.asarray(phase_time_left) * cfg.phase_time_scale
    np.clip(out, -cfg.clip, cfg.clip, out=out)
    return out


def build_observation(
    base_ang_vel, quat_wxyz, command, joint_pos, joint_vel, previous_action, ref_joint_pos,
    ref_contact, phase_time_left, config: ObservationConfig | None = None,
) -> np.ndarray:
    """The (65,) float32 observation of one robot: ``build_observation_batch`` on a batch of one."""
    args = [np.asarray(a, dtype=np.float64).reshape(1, -1) for a in (
        base_ang_vel, quat_wxyz, command, joint_pos, joint_vel, previous_action, ref_joint_pos,
        ref_contact, phase_time_left)]
    return build_observation_batch(*args, config=config)[0]


def split_observation(obs: np.ndarray) -> dict[str, np.ndarray]:
    """Named views of the blocks of a (..., 65) observation (for tests and debugging)."""
    return {name: obs[..., sl] for name, sl in OBSERVATION_LAYOUT}
