"""Whole-body Go2 kinematics and mass properties with pinocchio, from the project MJCF.

The pinocchio model is built from the same MJCF file the simulator loads
(``go2_common/model/go2.xml``, one source of truth), with a free-flyer base.

Conventions at this module's boundary
-------------------------------------
* **Joint order**: every ``(12,)`` joint array is in Unitree motor order
  ``FR, FL, RR, RL`` x ``(hip, thigh, calf)`` (``constants.JOINT_NAMES``).  The
  mapping to pinocchio's configuration/velocity indices is made by joint *name*
  when the model is loaded, never assumed.
* **Quaternions**: the API takes and returns **w-x-y-z** (``base_quat_wxyz``, as
  MuJoCo's ``qpos[3:7]`` and the Unitree IMU), the rotation world <- base.
  Pinocchio's free-flyer configuration stores **x-y-z-w**; the conversion happens
  only inside this module (``Go2Model.configuration``).  Input quaternions are
  normalised; a zero or non-finite quaternion raises ``ValueError``
  (``go2_common.rotations`` has the other rotation helpers, same convention).
* **Frames**: world (``odom``, z up) and base (body ``base``: x forward, y left,
  z up).  "Base frame" quantities are relative to the base origin and expressed
  in base axes.  "World" positions are in the world frame.
* **Feet**: the foot point is the centre of the foot collision sphere (MJCF geom
  ``FR_foot`` ...), as MuJoCo's ``geom_xpos``; the ground contact point is
  ``FOOT_RADIUS`` below it.
* **Velocity vector** (18): pinocchio's free-flyer convention, ``[v_base (3),
  omega_base (3), dq (12)]`` where ``v_base`` is the linear velocity of the base
  origin and ``omega_base`` the angular velocity, **both expressed in the base
  frame** (MuJoCo's freejoint ``qvel`` instead uses a world-frame linear velocity
  and a base-frame angular velocity); ``dq`` in motor order.
* **Units**: SI (m, rad, kg, N, N m).

Thread safety: a ``Go2Model`` owns one pinocchio ``Data`` buffer; use one instance
per thread.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pinocchio as pin

from go2_common.constants import (
    DEFAULT_JOINT_POSITIONS,
    FOOT_NAMES,
    JOINT_NAMES,
    NUM_JOINTS,
    NUM_LEGS,
)
from go2_common.rotations import normalize_quaternion

__all__ = [
    "Go2Model",
    "FootKinematics",
    "default_model_path",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
]


def default_model_path() -> Path:
    """Path of the packaged Go2 MJCF (``go2_common/model/go2.xml``)."""
    return Path(__file__).resolve().parent / "model" / "go2.xml"


def _normalised_quat_wxyz(quat_wxyz: np.ndarray) -> np.ndarray:
    if np.shape(quat_wxyz) != (4,):
        raise ValueError(f"quaternion must have shape (4,) (w, x, y, z), got {np.shape(quat_wxyz)}")
    return normalize_quaternion(quat_wxyz)


def quat_wxyz_to_xyzw(quat_wxyz: np.ndarray) -> np.ndarray:
    """(w, x, y, z) -> (x, y, z, w); same rotation."""
    q = np.asarray(quat_wxyz, dtype=float)
    return np.array([q[1], q[2], q[3], q[0]])


def quat_xyzw_to_wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    """(x, y, z, w) -> (w, x, y, z); same rotation."""
    q = np.asarray(quat_xyzw, dtype=float)
    return np.array([q[3], q[0], q[1], q[2]])


@dataclasses.dataclass(frozen=True)
class FootKinematics:
    """Foot kinematics at one configuration (arrays are fresh copies).

    Attributes:
        positions_world: ``(4, 3)`` foot-sphere centres, world frame, m.
        jacobians_world: ``(4, 3, 18)`` linear foot Jacobians: rows world-frame
            foot velocity (m/s); columns the 18-vector ``[v_base_b, omega_b, dq]``
            of the module docstring (``dq`` in motor order).
        leg_jacobians_base: ``(4, 3, 3)`` leg Jacobians ``d p_foot_base / d q_leg``
            (base frame, columns hip, thigh, calf), m/rad.
        rotation_world_base: ``(3, 3)`` base orientation ``R_world_base``.
    """

    positions_world: np.ndarray
    jacobians_world: np.ndarray
    leg_jacobians_base: np.ndarray
    rotation_world_base: np.ndarray

    def feedforward_torques(self, grf_world: np.ndarray) -> np.ndarray:
        """``tau = -J_leg^T R^T f`` per leg, ``(12,)`` N m, motor order.

        Same as ``Go2Model.feedforward_torques`` at this configuration; ``grf_world``
        ``(4, 3)`` is the force the ground exerts on each foot, world frame, N.
        """
        f = np.asarray(grf_world, dtype=float)
        if f.shape != (NUM_LEGS, 3):
            raise ValueError(f"grf_world must have shape (4, 3), got {f.shape}")
        f_base = f @ self.rotation_world_base  # rows: R^T f_leg
        return -np.matmul(f_base[:, None, :], self.leg_jacobians_base).reshape(NUM_JOINTS)


class Go2Model:
    """Pinocchio model of the Go2 built from the project MJCF, free-flyer base.

    The pinocchio ``Model`` and ``Data`` are created once and reused; the last
    configuration's kinematics is cached, so calling several query methods with
    the same arguments in one control tick computes the kinematics once.

    Attributes:
        model, data: the pinocchio objects (``model.nq == 19``, ``model.nv == 18``).
        mjcf_path: the MJCF file the model was built from.
        q_index: ``(12,)`` pinocchio configuration index of each motor-order joint.
        v_index: ``(12,)`` pinocchio velocity index of each motor-order joint.
        foot_frame_ids: pinocchio frame ids of the four foot-sphere centres.
    """

    def __init__(self, mjcf_path: str | Path | None = None):
        path = Path(mjcf_path) if mjcf_path is not None else default_model_path()
        if not path.is_file():
            raise FileNotFoundError(f"Go2 MJCF not found: {path}")
        self.mjcf_path = path
        model = pin.buildModelFromMJCF(str(path))
        if model.njoints < 2 or model.joints[1].shortname() != "JointModelFreeFlyer":
            # MJCF without a freejoint: add the free-flyer root ourselves.
            model = pin.buildModelFromMJCF(str(path), pin.JointModelFreeFlyer())
        if model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ValueError(f"{path}: expected a free-flyer base joint")
        self._base_joint_id = 1

        # Motor order <-> pinocchio order, by joint name.
        missing = [name for name in JOINT_NAMES if not model.existJointName(name)]
        if missing:
            raise ValueError(f"{path}: joints missing from the model: {missing}")
        joint_ids = [model.getJointId(name) for name in JOINT_NAMES]
        for name, jid in zip(JOINT_NAMES, joint_ids):
            if model.joints[jid].nq != 1 or model.joints[jid].nv != 1:
                raise ValueError(f"{path}: joint {name} is not a 1-DoF joint")
        if model.nv != 6 + NUM_JOINTS:
            raise ValueError(f"{path}: expected nv = 18, got {model.nv}")
        self.q_index = np.array([model.joints[j].idx_q for j in joint_ids], dtype=np.intp)
        self.v_index = np.array([model.joints[j].idx_v for j in joint_ids], dtype=np.intp)
        # Column permutation: [base 6 | motor-order joints] from pinocchio's v order.
        self._v_perm = np.concatenate([np.arange(6), self.v_index])

        # Foot frames at the centres of the foot collision spheres.
        geom_model = pin.buildGeomFromMJCF(model, str(path), pin.GeometryType.COLLISION)
        foot_ids = []
        for leg, foot in enumerate(FOOT_NAMES):
            if not geom_model.existGeometryName(foot):
                raise ValueError(f"{path}: foot geom {foot!r} not found")
            obj = geom_model.geometryObjects[geom_model.getGeometryId(foot)]
            calf_joint = joint_ids[3 * leg + 2]
            if obj.parentJoint != calf_joint:
                raise ValueError(f"{path}: foot geom {foot!r} is not attached to the calf")
            frame = pin.Frame(
                f"{foot}_center", obj.parentJoint, obj.parentFrame, obj.placement, pin.FrameType.OP_FRAME
            )
            foot_ids.append(model.addFrame(frame))
        self.foot_frame_ids = tuple(foot_ids)

        self.model = model
        self.data = model.createData()
        self._q_pin = pin.neutral(model)
        self._cache_key: np.ndarray | None = None  # q_pin of the cached kinematics
        self._jac_buf = np.zeros((NUM_LEGS, 6, model.nv))
        # Index of each leg's own 3x3 block in a (4, 3, 18) [base 6 | motor] Jacobian.
        legs = np.arange(NUM_LEGS)
        self._leg_block = (
            legs[:, None, None],
            np.arange(3)[None, :, None],
            6 + 3 * legs[:, None, None] + np.arange(3)[None, None, :],
        )

        self.total_mass: float = float(pin.computeTotalMass(model))
        #: Base body inertia alone (mass, CoM and rotational inertia about its CoM,
        #: base frame), as pinocchio's spatial inertia.
        self.base_body_inertia: pin.Inertia = pin.Inertia(model.inertias[self._base_joint_id])
        com, inertia = self.composite_inertia(DEFAULT_JOINT_POSITIONS)
        #: Whole-robot CoM in the base frame at the default pose, m.
        self.default_com_base: np.ndarray = com
        #: Whole-robot (composite) rotational inertia about the CoM at the default
        #: pose, base axes, kg m^2: the MPC's single-rigid-body inertia.
        self.default_inertia_base: np.ndarray = inertia

    # ------------------------------------------------------------------ helpers
    def configuration(
        self, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, q: np.ndarray
    ) -> np.ndarray:
        """Pinocchio configuration (19,) from base pose and motor-order joints.

        Args:
            base_pos: ``(3,)`` base origin in the world frame, m.
            base_quat_wxyz: ``(4,)`` base orientation, **w-x-y-z** (world <- base).
            q: ``(12,)`` joint angles, motor order, rad.

        Returns:
            A new ``(19,)`` array ``[pos, quat x-y-z-w, joints in pinocchio order]``.
        """
        out = np.empty(self.model.nq)
        self._fill_configuration(out, base_pos, base_quat_wxyz, q)
        return out

    def _fill_configuration(self, out, base_pos, base_quat_wxyz, q) -> None:
        q = np.asarray(q, dtype=float)
        if q.shape != (NUM_JOINTS,):
            raise ValueError(f"q must have shape ({NUM_JOINTS},), got {q.shape}")
        pos = np.asarray(base_pos, dtype=float)
        if pos.shape != (3,):
            raise ValueError(f"base_pos must have shape (3,), got {pos.shape}")
        quat = _normalised_quat_wxyz(base_quat_wxyz)
        out[0:3] = pos
        out[3:6] = quat[1:4]
        out[6] = quat[0]
        out[self.q_index] = q

    def motor_order_velocity_columns(self, matrix: np.ndarray) -> np.ndarray:
        """Reorder the last axis of a pinocchio ``(..., 18)`` matrix to ``[base 6 | motor order]``."""
        return np.asarray(matrix)[..., self._v_perm]

    def _update(self, base_pos, base_quat_wxyz, q) -> None:
        """Forward kinematics, joint Jacobians and frame placements, cached."""
        self._fill_configuration(self._q_pin, base_pos, base_quat_wxyz, q)
        if self._cache_key is not None and np.array_equal(self._cache_key, self._q_pin):
            return
        pin.computeJointJacobians(self.model, self.data, self._q_pin)  # includes FK
        pin.updateFramePlacements(self.model, self.data)
        self._cache_key = self._q_pin.copy()

    _IDENTITY_QUAT = np.array([1.0, 0.0, 0.0, 0.0])
    _ZERO3 = np.zeros(3)

    # --------------------------------------------------------- mass properties
    def com_base(self, q: np.ndarray) -> np.ndarray:
        """Whole-robot centre of mass in the base frame.

        Args:
            q: ``(12,)`` joint angles, motor order, rad.

        Returns:
            ``(3,)`` CoM relative to the base origin, base frame, m.
        """
        q_pin = self.configuration(self._ZERO3, self._IDENTITY_QUAT, q)
        return np.array(pin.centerOfMass(self.model, self.data, q_pin, False))

    def composite_inertia(
        self, q: np.ndarray = DEFAULT_JOINT_POSITIONS
    ) -> tuple[np.ndarray, np.ndarray]:
        """Whole-robot CoM and rotational inertia about the CoM (base axes).

        This is the inertia of the robot frozen at joint angles ``q`` (the
        single-rigid-body model of the MPC uses it at the default pose:
        ``default_inertia_base``).

        Args:
            q: ``(12,)`` joint angles, motor order, rad (default: standing pose).

        Returns:
            ``(com_base (3,), inertia (3, 3))``: CoM relative to the base origin in
            the base frame (m), and the inertia tensor about the CoM in base axes
            (kg m^2).
        """
        q_pin = self.configuration(self._ZERO3, self._IDENTITY_QUAT, q)
        pin.ccrba(self.model, self.data, q_pin, np.zeros(self.model.nv))
        self._cache_key = None  # ccrba overwrote the kinematics in data
        com = np.array(self.data.com[0])
        inertia = np.array(self.data.Ig.inertia)
        return com, inertia

    # ------------------------------------------------------------- kinematics
    def foot_positions_world(
        self, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, q: np.ndarray
    ) -> np.ndarray:
        """Foot-sphere centres in the world frame.

        Args:
            base_pos: ``(3,)`` base origin, world frame, m.
            base_quat_wxyz: ``(4,)`` base orientation, w-x-y-z (world <- base).
            q: ``(12,)`` joint angles, motor order, rad.

        Returns:
            ``(4, 3)`` foot centres, world frame, m, leg order FR, FL, RR, RL.
        """
        self._update(base_pos, base_quat_wxyz, q)
        return np.array([self.data.oMf[f].translation for f in self.foot_frame_ids])

    def foot_positions_base(self, q: np.ndarray) -> np.ndarray:
        """Foot-sphere centres relative to the base origin, base frame, ``(4, 3)``, m."""
        return self.foot_positions_world(self._ZERO3, self._IDENTITY_QUAT, q)

    def foot_jacobians_world(
        self, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, q: np.ndarray
    ) -> np.ndarray:
        """Linear foot Jacobians, world-aligned rows, ``(4, 3, 18)``.

        ``J[leg] @ nu`` is the world-frame velocity (m/s) of the foot centre, with
        ``nu = [v_base_b, omega_b, dq]``: base linear and angular velocity in the
        **base** frame (pinocchio free-flyer convention) and ``dq`` in motor
        order.  The joint columns ``J[leg][:, 6:]`` equal ``R_world_base @ J_leg``
        (base-frame leg Jacobian) in the leg's three columns and zero elsewhere.

        Args:
            base_pos: ``(3,)`` base origin, world frame, m.
            base_quat_wxyz: ``(4,)`` base orientation, w-x-y-z (world <- base).
            q: ``(12,)`` joint angles, motor order, rad.
        """
        return self._stacked_jacobians(base_pos, base_quat_wxyz, q)

    def foot_jacobians_base(self, q: np.ndarray) -> np.ndarray:
        """Leg Jacobians ``d p_foot_base / d q_leg`` from pinocchio, ``(4, 3, 3)``.

        Rows base-frame x, y, z of the foot centre relative to the base origin;
        columns the leg's hip, thigh, calf; m/rad.  Same quantity as
        ``leg_kinematics.foot_jacobians_base``.
        """
        return self._leg_jacobians_base(self._ZERO3, self._IDENTITY_QUAT, q)

    def _leg_jacobians_base(self, base_pos, base_quat_wxyz, q) -> np.ndarray:
        jac_leg_world = self._stacked_jacobians(base_pos, base_quat_wxyz, q)[self._leg_block]
        # World-aligned rows -> base rows: R_world_base^T @ J.
        return np.matmul(self.data.oMi[self._base_joint_id].rotation.T, jac_leg_world)

    def foot_kinematics(
        self, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, q: np.ndarray
    ) -> FootKinematics:
        """All foot kinematics of one control tick from one kinematics pass.

        Args:
            base_pos: ``(3,)`` base origin, world frame, m.
            base_quat_wxyz: ``(4,)`` base orientation, w-x-y-z (world <- base).
            q: ``(12,)`` joint angles, motor order, rad.
        """
        jac = self._stacked_jacobians(base_pos, base_quat_wxyz, q)
        R = np.array(self.data.oMi[self._base_joint_id].rotation)
        pos = np.array([self.data.oMf[f].translation for f in self.foot_frame_ids])
        leg_jac = np.matmul(R.T, jac[self._leg_block])
        return FootKinematics(pos, jac, leg_jac, R)

    def _stacked_jacobians(self, base_pos, base_quat_wxyz, q) -> np.ndarray:
        """(4, 3, 18) world-aligned linear foot Jacobians, columns [base 6 | motor order]."""
        self._update(base_pos, base_quat_wxyz, q)
        buf = self._jac_buf
        for leg, f in enumerate(self.foot_frame_ids):
            buf[leg] = pin.getFrameJacobian(self.model, self.data, f, pin.LOCAL_WORLD_ALIGNED)
        return buf[:, :3, self._v_perm]

    # -------------------------------------------------------------- torques
    def feedforward_torques(
        self, q: np.ndarray, grf_world: np.ndarray, base_quat_wxyz: np.ndarray
    ) -> np.ndarray:
        """Joint torques that make the feet exert the given ground reaction forces.

        ``tau_leg = -J_leg^T (R_world_base^T f_world)`` per leg, with ``J_leg`` the
        base-frame leg Jacobian at the foot-sphere centre (equivalently
        ``-J_world[:, 6:]^T f_world``).  ``f`` is the force the **ground exerts on
        the foot**, so in stance (f_z > 0) the legs push down on the ground; a
        swing leg with ``f = 0`` gets zero torque.  Gravity and inertia of the legs
        are not compensated (the paper's ``tau_ff = -J^T f``).

        Args:
            q: ``(12,)`` joint angles, motor order, rad.
            grf_world: ``(4, 3)`` ground reaction force on each foot, world frame, N,
                leg order FR, FL, RR, RL.
            base_quat_wxyz: ``(4,)`` base orientation, w-x-y-z (world <- base).

        Returns:
            ``(12,)`` joint torques, motor order, N m.
        """
        f = np.asarray(grf_world, dtype=float)
        if f.shape != (NUM_LEGS, 3):
            raise ValueError(f"grf_world must have shape (4, 3), got {f.shape}")
        # The Jacobian does not depend on the base position: reuse the cached
        # kinematics, whatever position it was computed at, when q and the
        # orientation match.
        pos = self._cache_key[0:3] if self._cache_key is not None else self._ZERO3
        jac_leg_world = self._stacked_jacobians(pos, base_quat_wxyz, q)[self._leg_block]
        # tau_leg = -(R J_leg)^T f_world = -J_leg^T R^T f_world.
        return -np.matmul(f[:, None, :], jac_leg_world).reshape(NUM_JOINTS)
