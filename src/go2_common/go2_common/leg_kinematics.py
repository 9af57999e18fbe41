"""Analytic Unitree Go2 leg kinematics (numpy only).

Frames and conventions
----------------------
* **Base frame**: the frame of the MJCF body ``base`` (REP-103: x forward, y left,
  z up), origin at the base body origin.  Every position, velocity and Jacobian in
  this module is expressed in the base frame and relative to the base origin,
  i.e. it is the foot *relative to the trunk*, independent of the base pose.
* **Foot point**: the centre of the foot collision sphere (radius
  ``constants.FOOT_RADIUS``), ``CALF_LENGTH`` below the calf joint along the calf.
  The ground contact point is one foot radius below it.
* **Units**: metres, radians, metres per second, radians per second.
* **Joint order**: Unitree motor order ``FR, FL, RR, RL`` x ``(hip, thigh, calf)``
  (``constants.JOINT_NAMES``); a full configuration is a ``(12,)`` array, per-leg
  results are ``(4, 3)`` (positions/velocities) or ``(4, 3, 3)`` (Jacobians), leg
  index = ``constants.LEG_NAMES`` order.  The vectorised functions also accept
  leading batch dimensions: ``(..., 12) -> (..., 4, 3)``.

Geometry (Go2, as the MJCF): the hip joint sits at ``HIP_POSITIONS_BASE[leg]`` and
rotates about the base x axis; the thigh joint is offset laterally by
``side * THIGH_OFFSET_Y`` (side = +1 left, -1 right) and rotates about the hip-frame
y axis, as does the calf joint, ``THIGH_LENGTH`` below the thigh joint.  With
``c = cos, s = sin``, ``q = (q1, q2, q3)`` (hip, thigh, calf)::

    a = l2 sin q2 + l3 sin(q2 + q3)        # forward reach in the leg plane
    b = l2 cos q2 + l3 cos(q2 + q3)        # downward reach in the leg plane
    p - p_hip = ( -a,
                  side*l1*c1 + b*s1,
                  side*l1*s1 - b*c1 )

so ``q = 0`` is the leg straight down and a positive thigh angle swings the foot
backwards; the Go2 knee bends backwards with a negative calf angle.

Inverse kinematics branch
-------------------------
Two geometric choices are made, both matching the Go2 standing/walking posture:

* **knee backward**: calf angle ``q3 <= 0`` (the Go2 calf range is negative);
* **foot below the thigh axis**: ``b >= 0`` (the foot is on the "down" side of
  the thigh joint in the leg plane).  The other hip solution (``b < 0``) puts the
  thigh upside down and is never used for locomotion.

The IK is purely geometric: it does not clip to joint limits (use
``within_joint_limits`` to check).
"""

from __future__ import annotations

import math

import numpy as np

from go2_common.constants import (
    CALF_LENGTH,
    HIP_POSITIONS_BASE,
    JOINT_LOWER_LIMITS,
    JOINT_UPPER_LIMITS,
    LEG_NAMES,
    LEG_SIDE_SIGN,
    NUM_JOINTS,
    NUM_LEGS,
    THIGH_LENGTH,
    THIGH_OFFSET_Y,
)

__all__ = [
    "UnreachableFootError",
    "leg_forward_kinematics",
    "foot_positions_base",
    "leg_jacobian",
    "foot_jacobians_base",
    "foot_positions_and_jacobians_base",
    "foot_velocities_base",
    "calf_angular_velocities_base",
    "leg_inverse_kinematics",
    "inverse_kinematics",
    "joint_velocities_from_foot_velocities",
    "within_joint_limits",
    "MAX_LEG_REACH",
]

_L1 = THIGH_OFFSET_Y
_L2 = THIGH_LENGTH
_L3 = CALF_LENGTH
#: Largest distance from the thigh joint to the foot centre (leg straight), m.
MAX_LEG_REACH = _L2 + _L3
#: Smallest distance from the thigh joint to the foot centre (knee fully folded), m.
_MIN_LEG_REACH = abs(_L2 - _L3)
#: Slack (m) within which a target on the workspace boundary is accepted as reachable
#: (round-off of a fully stretched leg) and snapped onto the boundary.
_REACH_TOL = 1e-9


class UnreachableFootError(ValueError):
    """A requested foot position lies outside a leg's reachable workspace.

    Attributes:
        legs: indices (``constants.LEG_NAMES`` order) of the unreachable legs.
    """

    def __init__(self, message: str, legs: tuple[int, ...] = ()):
        super().__init__(message)
        self.legs = legs


def _check_leg(leg: int) -> int:
    if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or not 0 <= leg < NUM_LEGS:
        raise ValueError(f"leg must be an integer in [0, {NUM_LEGS}), got {leg!r}")
    return int(leg)


def _as_legs(q: np.ndarray) -> np.ndarray:
    """(..., 12) motor-order array -> (..., 4, 3)."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (NUM_JOINTS,):
        raise ValueError(f"expected a (..., {NUM_JOINTS}) joint array, got shape {q.shape}")
    return q.reshape(q.shape[:-1] + (NUM_LEGS, 3))


# --------------------------------------------------------------------------- FK
def _fk(q_leg: np.ndarray, hip: np.ndarray, side: np.ndarray) -> np.ndarray:
    """Foot centre in the base frame; q_leg (..., 3), hip (..., 3), side (...)."""
    q1, q2, q3 = q_leg[..., 0], q_leg[..., 1], q_leg[..., 2]
    c1, s1 = np.cos(q1), np.sin(q1)
    q23 = q2 + q3
    a = _L2 * np.sin(q2) + _L3 * np.sin(q23)
    b = _L2 * np.cos(q2) + _L3 * np.cos(q23)
    y0 = side * _L1
    return hip + np.stack([-a, y0 * c1 + b * s1, y0 * s1 - b * c1], axis=-1)


def _jac(q_leg: np.ndarray, side: np.ndarray) -> np.ndarray:
    """d p_foot_base / d q_leg, (..., 3, 3) (rows x y z, columns hip thigh calf)."""
    q1, q2, q3 = q_leg[..., 0], q_leg[..., 1], q_leg[..., 2]
    c1, s1 = np.cos(q1), np.sin(q1)
    q23 = q2 + q3
    s23, c23 = np.sin(q23), np.cos(q23)
    a = _L2 * np.sin(q2) + _L3 * s23
    b = _L2 * np.cos(q2) + _L3 * c23
    y0 = side * _L1
    zero = np.zeros_like(q1)
    J = np.empty(q_leg.shape[:-1] + (3, 3))
    J[..., 0, 0] = zero
    J[..., 0, 1] = -b
    J[..., 0, 2] = -_L3 * c23
    J[..., 1, 0] = -y0 * s1 + b * c1
    J[..., 1, 1] = -a * s1
    J[..., 1, 2] = -_L3 * s23 * s1
    J[..., 2, 0] = y0 * c1 + b * s1
    J[..., 2, 1] = a * c1
    J[..., 2, 2] = _L3 * s23 * c1
    return J


def leg_forward_kinematics(leg: int, q_leg: np.ndarray) -> np.ndarray:
    """Foot centre of one leg in the base frame.

    Args:
        leg: leg index, ``constants.LEG_NAMES`` order (0 FR, 1 FL, 2 RR, 3 RL).
        q_leg: ``(3,)`` joint angles (hip, thigh, calf), rad.

    Returns:
        ``(3,)`` foot-sphere centre relative to the base origin, base frame, m.
    """
    leg = _check_leg(leg)
    q_leg = np.asarray(q_leg, dtype=float)
    if q_leg.shape != (3,):
        raise ValueError(f"q_leg must have shape (3,), got {q_leg.shape}")
    return _fk(q_leg, HIP_POSITIONS_BASE[leg], LEG_SIDE_SIGN[leg])


def foot_positions_base(q: np.ndarray) -> np.ndarray:
    """Foot centres of all four legs in the base frame.

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.

    Returns:
        ``(..., 4, 3)`` foot-sphere centres relative to the base origin, base frame, m.
    """
    return _fk(_as_legs(q), HIP_POSITIONS_BASE, LEG_SIDE_SIGN)


def leg_jacobian(leg: int, q_leg: np.ndarray) -> np.ndarray:
    """Leg Jacobian ``d p_foot_base / d q_leg`` of one leg.

    Args:
        leg: leg index (0 FR, 1 FL, 2 RR, 3 RL).
        q_leg: ``(3,)`` joint angles (hip, thigh, calf), rad.

    Returns:
        ``(3, 3)``: rows are the base-frame x, y, z of the foot centre (m), columns
        hip, thigh, calf (rad); units m/rad.
    """
    leg = _check_leg(leg)
    q_leg = np.asarray(q_leg, dtype=float)
    if q_leg.shape != (3,):
        raise ValueError(f"q_leg must have shape (3,), got {q_leg.shape}")
    return _jac(q_leg, LEG_SIDE_SIGN[leg])


def foot_jacobians_base(q: np.ndarray) -> np.ndarray:
    """Leg Jacobians of all four legs, base frame.

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.

    Returns:
        ``(..., 4, 3, 3)``; ``J[..., leg]`` maps the leg's ``(hip, thigh, calf)``
        joint velocities (rad/s) to the foot-centre velocity relative to the base,
        expressed in the base frame (m/s).  The joint-space force of a foot force
        ``f`` (base frame, N) on leg ``leg`` is ``J[leg].T @ f`` (N m).
    """
    return _jac(_as_legs(q), LEG_SIDE_SIGN)


def foot_positions_and_jacobians_base(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(foot_positions_base(q), foot_jacobians_base(q))`` in one pass (shared trig).

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.

    Returns:
        ``(p (..., 4, 3), J (..., 4, 3, 3))``, base frame, m and m/rad.
    """
    q_leg = _as_legs(q)
    q1, q2, q3 = q_leg[..., 0], q_leg[..., 1], q_leg[..., 2]
    c1, s1 = np.cos(q1), np.sin(q1)
    q23 = q2 + q3
    s23, c23 = np.sin(q23), np.cos(q23)
    a = _L2 * np.sin(q2) + _L3 * s23
    b = _L2 * np.cos(q2) + _L3 * c23
    y0 = LEG_SIDE_SIGN * _L1
    p = np.empty(q_leg.shape)
    p[..., 0] = HIP_POSITIONS_BASE[:, 0] - a
    p[..., 1] = HIP_POSITIONS_BASE[:, 1] + y0 * c1 + b * s1
    p[..., 2] = HIP_POSITIONS_BASE[:, 2] + y0 * s1 - b * c1
    J = np.empty(q_leg.shape[:-1] + (3, 3))
    J[..., 0, 0] = 0.0
    J[..., 0, 1] = -b
    J[..., 0, 2] = -_L3 * c23
    J[..., 1, 0] = b * c1 - y0 * s1
    J[..., 1, 1] = -a * s1
    J[..., 1, 2] = -_L3 * s23 * s1
    J[..., 2, 0] = p[..., 1] - HIP_POSITIONS_BASE[:, 1]
    J[..., 2, 1] = a * c1
    J[..., 2, 2] = _L3 * s23 * c1
    return p, J


def foot_velocities_base(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Foot-centre velocities relative to the base, from joint velocities.

    This is the velocity of the foot with respect to the base origin as seen from
    the (possibly moving) base frame, expressed in the base frame: ``J(q) dq``.  It
    does not include the base's own linear or angular velocity (world-frame foot
    velocity = ``R (v_base_b + omega_b x p_foot_b + J dq)``).

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.
        dq: ``(..., 12)`` joint velocities, motor order, rad/s.

    Returns:
        ``(..., 4, 3)`` foot velocities, base frame, m/s.
    """
    J = foot_jacobians_base(q)
    return np.einsum("...ij,...j->...i", J, _as_legs(dq))


def calf_angular_velocities_base(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
    """Angular velocity of each calf (and the foot sphere welded to it) relative to the base.

    The hip joint turns about the base x axis; the thigh and calf joints about the
    hip-frame y axis, i.e. the base y axis turned by the hip angle ``q1`` about x,
    ``(0, cos q1, sin q1)``.  So ``omega_calf = dq1 e_x + (dq2 + dq3) (0, cos q1, sin q1)``
    (base frame; the world-frame angular velocity of the calf is
    ``R (omega_base_b + omega_calf)``).  A rolling foot sphere's centre moves at
    ``omega_calf_world x (r n)`` (``n`` the ground normal, ``r`` its radius).

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.
        dq: ``(..., 12)`` joint velocities, motor order, rad/s.

    Returns:
        ``(..., 4, 3)`` angular velocities, base frame, rad/s.
    """
    if isinstance(q, np.ndarray) and isinstance(dq, np.ndarray) and q.shape == dq.shape == (NUM_JOINTS,):
        # Fast path for one configuration (the estimator's per-tick call): a handful of
        # scalars, where numpy's per-call overhead dominates.
        ql, dql = q.tolist(), dq.tolist()
        rows = []
        for i in range(0, NUM_JOINTS, 3):
            rate = dql[i + 1] + dql[i + 2]
            rows.append((dql[i], rate * math.cos(ql[i]), rate * math.sin(ql[i])))
        return np.array(rows)
    q_leg = _as_legs(q)
    dq_leg = _as_legs(dq)
    q1 = q_leg[..., 0]
    pitch_rate = dq_leg[..., 1] + dq_leg[..., 2]
    out = np.empty(np.broadcast_shapes(q_leg.shape, dq_leg.shape))
    out[..., 0] = dq_leg[..., 0]
    out[..., 1] = pitch_rate * np.cos(q1)
    out[..., 2] = pitch_rate * np.sin(q1)
    return out


# --------------------------------------------------------------------------- IK
def _project_to_workspace(d: np.ndarray) -> np.ndarray:
    """Euclidean projection of foot positions relative to the hip onto the workspace.

    The reachable set of the foot centre relative to the hip joint is a solid of
    revolution about the hip (x) axis.  In the half plane ``(x, rho)``, with
    ``rho = sqrt(y^2 + z^2)`` the distance from the axis, it is
    ``{rho >= l1, x^2 + rho^2 - l1^2 <= L^2}`` (``L = l2 + l3``; the inner limit
    ``|l2 - l3|`` is zero for the Go2).  Projecting in that half plane and keeping
    the angle about the axis gives the exact 3-D projection.
    """
    x = d[..., 0]
    rho = np.hypot(d[..., 1], d[..., 2])
    big_r = np.hypot(MAX_LEG_REACH, _L1)
    norm = np.hypot(x, rho)
    # Outside the disc of radius big_r: radial projection.
    scale = np.where(norm > big_r, big_r / np.maximum(norm, 1e-300), 1.0)
    x_new = x * scale
    rho_new = rho * scale
    # Inside the cylinder rho < l1 (or brought into it by the radial projection):
    # the projection is (x, l1), or the corner (+-L, l1) when |x| > L.
    inner = rho_new < _L1
    x_new = np.where(inner, np.clip(x, -MAX_LEG_REACH, MAX_LEG_REACH), x_new)
    rho_new = np.where(inner, _L1, rho_new)
    # Direction about the axis: kept; on the axis choose "straight down".
    on_axis = rho < 1e-12
    safe_rho = np.where(on_axis, 1.0, rho)
    uy = np.where(on_axis, 0.0, d[..., 1] / safe_rho)
    uz = np.where(on_axis, -1.0, d[..., 2] / safe_rho)
    return np.stack([x_new, rho_new * uy, rho_new * uz], axis=-1)


def _ik(p: np.ndarray, hip: np.ndarray, side: np.ndarray, clamp: bool) -> np.ndarray:
    """Vectorised IK; p, hip (..., 3), side (...).  Returns (..., 3)."""
    d = p - hip
    if clamp:
        d = _project_to_workspace(d)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    b2 = y * y + z * z - _L1 * _L1
    r2 = x * x + b2
    bad = (
        (b2 < -2.0 * _L1 * _REACH_TOL)
        | (r2 > (MAX_LEG_REACH + _REACH_TOL) ** 2)
        | (np.sqrt(np.maximum(r2, 0.0)) < _MIN_LEG_REACH - _REACH_TOL)
        | ~np.isfinite(r2)
    )
    if np.any(bad):
        raise UnreachableFootError(
            "foot position outside the reachable workspace (the foot centre must be"
            f" <= {MAX_LEG_REACH:.4f} m from the thigh joint and >= {_L1:.4f} m from the"
            " hip axis); pass clamp=True to project onto the workspace"
        )
    b = np.sqrt(np.maximum(b2, 0.0))  # branch: foot below the thigh axis (b >= 0)
    a = -x
    cos_q3 = (r2 - _L2 * _L2 - _L3 * _L3) / (2.0 * _L2 * _L3)
    q3 = -np.arccos(np.clip(cos_q3, -1.0, 1.0))  # branch: knee backward (q3 <= 0)
    q2 = np.arctan2(a, b) - np.arctan2(_L3 * np.sin(q3), _L2 + _L3 * np.cos(q3))
    q1 = np.arctan2(z, y) - np.arctan2(-b, side * _L1)
    q1 = (q1 + np.pi) % (2.0 * np.pi) - np.pi
    q2 = (q2 + np.pi) % (2.0 * np.pi) - np.pi
    return np.stack([q1, q2, q3], axis=-1)


def leg_inverse_kinematics(leg: int, p_foot_base: np.ndarray, clamp: bool = False) -> np.ndarray:
    """Joint angles of one leg that put its foot centre at ``p_foot_base``.

    Branch: knee backward (calf ``<= 0``) and foot below the thigh axis (see the
    module docstring).  Joint limits are not enforced.

    Args:
        leg: leg index (0 FR, 1 FL, 2 RR, 3 RL).
        p_foot_base: ``(3,)`` foot-sphere centre relative to the base origin, base
            frame, m.
        clamp: if False (default) an unreachable target raises
            ``UnreachableFootError``; if True the target is first replaced by its
            closest point (Euclidean) in the leg's reachable workspace, so the
            returned angles put the foot as near the target as geometry allows.

    Returns:
        ``(3,)`` (hip, thigh, calf) angles, rad, hip and thigh wrapped to [-pi, pi).

    Raises:
        UnreachableFootError: target unreachable and ``clamp`` is False.
    """
    leg = _check_leg(leg)
    p = np.asarray(p_foot_base, dtype=float)
    if p.shape != (3,):
        raise ValueError(f"p_foot_base must have shape (3,), got {p.shape}")
    try:
        return _ik(p, HIP_POSITIONS_BASE[leg], LEG_SIDE_SIGN[leg], clamp)
    except UnreachableFootError as exc:
        raise UnreachableFootError(f"{LEG_NAMES[leg]}: {exc}", legs=(leg,)) from None


def inverse_kinematics(p_feet_base: np.ndarray, clamp: bool = False) -> np.ndarray:
    """Joint angles of all four legs from the four foot-centre positions.

    Args:
        p_feet_base: ``(..., 4, 3)`` foot-sphere centres relative to the base
            origin, base frame, m, leg order FR, FL, RR, RL.
        clamp: see ``leg_inverse_kinematics``.

    Returns:
        ``(..., 12)`` joint angles, motor order, rad.

    Raises:
        UnreachableFootError: some target unreachable and ``clamp`` is False
            (``.legs`` lists the offending legs).
    """
    p = np.asarray(p_feet_base, dtype=float)
    if p.shape[-2:] != (NUM_LEGS, 3):
        raise ValueError(f"p_feet_base must have shape (..., 4, 3), got {p.shape}")
    try:
        q = _ik(p, HIP_POSITIONS_BASE, LEG_SIDE_SIGN, clamp)
    except UnreachableFootError:
        # Find the offending legs (error path only).
        bad = []
        for leg in range(NUM_LEGS):
            try:
                _ik(p[..., leg, :], HIP_POSITIONS_BASE[leg], LEG_SIDE_SIGN[leg], False)
            except UnreachableFootError:
                bad.append(leg)
        names = ", ".join(LEG_NAMES[i] for i in bad)
        raise UnreachableFootError(
            f"foot position of leg(s) {names} outside the reachable workspace;"
            " pass clamp=True to project onto the workspace",
            legs=tuple(bad),
        ) from None
    return q.reshape(q.shape[:-2] + (NUM_JOINTS,))


def joint_velocities_from_foot_velocities(
    q: np.ndarray,
    v_feet_base: np.ndarray,
    singular_threshold: float = 0.02,
    max_damping: float = 0.02,
) -> np.ndarray:
    """Joint velocities that produce the given foot velocities (velocity IK).

    Per leg, ``dq = J^T (J J^T + lambda^2 I)^-1 v`` (damped least squares) with
    an adaptive damping that is zero away from singularities, so the result is
    exactly ``J^-1 v`` there: with ``sigma`` the smallest singular value of the
    leg Jacobian, ``lambda^2 = (1 - (sigma / singular_threshold)^2) max_damping^2``
    when ``sigma < singular_threshold`` and 0 otherwise.  Near a stretched knee
    (calf angle -> 0) the velocity along the leg is then attenuated instead of
    blowing up.

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.
        v_feet_base: ``(..., 4, 3)`` foot velocities relative to the base, base
            frame, m/s (the quantity ``foot_velocities_base`` returns).
        singular_threshold: singular value (m/rad) below which damping starts.
        max_damping: damping ``lambda`` (m/rad) at an exact singularity.

    Returns:
        ``(..., 12)`` joint velocities, motor order, rad/s.
    """
    J = foot_jacobians_base(q)
    v = np.asarray(v_feet_base, dtype=float)
    if v.shape[-2:] != (NUM_LEGS, 3):
        raise ValueError(f"v_feet_base must have shape (..., 4, 3), got {v.shape}")
    sigma_min = np.linalg.svd(J, compute_uv=False)[..., -1]
    ratio = np.clip(sigma_min / singular_threshold, 0.0, 1.0)
    lam2 = (1.0 - ratio * ratio) * max_damping**2
    JJt = J @ np.swapaxes(J, -1, -2) + lam2[..., None, None] * np.eye(3)
    w = np.linalg.solve(JJt, v[..., None])[..., 0]
    dq = np.einsum("...ji,...j->...i", J, w)
    return dq.reshape(dq.shape[:-2] + (NUM_JOINTS,))


def within_joint_limits(q: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """Whether joint angles lie within the Go2 joint limits (``constants``).

    Args:
        q: ``(..., 12)`` joint angles, motor order, rad.
        margin: required distance from each limit, rad.

    Returns:
        ``(...)`` boolean array (a Python-compatible numpy bool for a single ``q``).
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (NUM_JOINTS,):
        raise ValueError(f"expected a (..., {NUM_JOINTS}) joint array, got shape {q.shape}")
    return np.all((q >= JOINT_LOWER_LIMITS + margin) & (q <= JOINT_UPPER_LIMITS - margin), axis=-1)
