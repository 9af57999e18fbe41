"""The PyBullet back-end of the bridge: the Go2 URDF in Bullet's multibody dynamics.

``backend.SimBackend`` supplies the interface, the motor law and everything else that
does not depend on the engine; this module adds PyBullet (``pybullet_model`` builds the
bodies).  What it does, and where it differs from MuJoCo (docs/pybullet.md):

* Joints: torque control (``TORQUE_CONTROL``, re-sent every physics step, as PyBullet
  clears applied torques after a step).  PyBullet's default velocity motor of each joint
  is kept, with target velocity 0 and a maximum force of the URDF's joint friction
  (0.2 N m): a constraint force bounded by the friction, which is what MuJoCo's
  ``frictionloss`` is.  Viscous damping is PyBullet's ``jointDamping`` (the URDF's 2 N m
  s/rad, or ``scene.joint_damping``), applied explicitly where MuJoCo integrates it
  implicitly; and PyBullet has no joint armature (the MJCF's 0.01 kg m^2 reflected rotor
  inertia).  Without it, damping mode (kd 5 + 2) on a folded leg oscillates at 2 ms steps,
  so this engine runs at ``PHYSICS_DT`` 0.001 s: two physics steps per tick, the motor law
  recomputed before each, as MuJoCo does at that step.
* Bodies: the base's linear and angular damping (PyBullet's default 0.04) are off, as in
  MuJoCo; every robot link has friction 1 and the ground the scene's: Bullet multiplies
  the two, so a contact has the ground's coefficient, as MuJoCo's ground priority gives.
* Sensors: joint q, dq from the joint states; ddq and the accelerometer are finite
  differences of the joint and IMU velocities over the last physics step (what MuJoCo's
  semi-implicit Euler step gives for them too); tau_est is the torque applied; the IMU
  quaternion and gyroscope come from the base state; a foot's force is the sum of the
  normal forces of its calf's contacts within ``FOOT_TOUCH_RADIUS_M`` of the foot centre
  (MuJoCo's touch site).  After a reset or a payload change, before the next step, the
  foot forces read 0 (PyBullet computes contact forces only in a step); after a reset the
  accelerometer reads rest.
* PyBullet's base pose and velocity are those of the base's centre of mass and inertial
  frame; every reading and ``ground_truth`` is converted to the base link frame.

Frames, units and shapes as in ``backend``: world z up, base x forward, y left, z up,
quaternions w-x-y-z (PyBullet's x-y-z-w only at its calls), joints in motor order.
Deterministic: each reset rebuilds the world (no state carried between episodes).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pybullet as pb

from go2_common import constants as C
from go2_common.rotations import quaternion_to_rotation_matrix, rotation_matrix_to_quaternion
from go2_common.scene import SceneConfig
from go2_common.urdf import BASE_LINK
from sim_bridge_node import pybullet_model as model
from sim_bridge_node.backend import RawReadings, SimBackend, SimulatorConfig
from sim_bridge_node.engines import ENGINE_PHYSICS_DT

#: The physics step this engine runs at, s (see the module docstring: no armature).
PHYSICS_DT = ENGINE_PHYSICS_DT["pybullet"]
#: Radius around a foot centre within which contacts count as that foot's, m: the MJCF's
#: foot touch site (go2.xml, ``<site name="FR_foot" size="0.032">``).
FOOT_TOUCH_RADIUS_M = 0.032
#: A closest-point query reaches this far, m: more than the base's spawn height (1 m).
_QUERY_DISTANCE_M = 2.0


def _wxyz(quat_xyzw) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return np.array([w, x, y, z], dtype=float)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, a, b)  # MuJoCo's quaternion product (w-x-y-z), math only
    return out


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (np.cross costs ~20x more per call, twice a physics step)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _quat_conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


class PyBulletGo2Simulator(SimBackend):
    """The Go2 in PyBullet (a DIRECT connection of its own) behind the Go2 motor interface.

    ``config``: the physics step must be ``PHYSICS_DT`` (the default here); every other
    setting as for MuJoCo.  Call ``close()`` when done (or let the object go).
    """

    engine = "pybullet"

    def __init__(self, config: SimulatorConfig | None = None) -> None:
        config = config or SimulatorConfig(scene=SceneConfig(physics_dt=PHYSICS_DT))
        if config.physics_dt != PHYSICS_DT:
            raise ValueError(
                f"the PyBullet engine runs at physics_dt {PHYSICS_DT} s, not {config.physics_dt}: "
                "PyBullet has no joint armature and damps explicitly, so damping mode on a folded "
                "leg oscillates at 0.002 s steps (docs/pybullet.md)")
        super().__init__(config)
        self._client = pb.connect(pb.DIRECT)
        self._robot = self._ground = -1
        self._wrench = np.zeros(6)
        self.reset(self.config.seed)

    def close(self) -> None:
        if self._client >= 0 and pb.isConnected(physicsClientId=self._client):
            pb.disconnect(physicsClientId=self._client)
        self._client = -1

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # noqa: BLE001 - at interpreter exit pybullet may be gone already
            pass

    # ---------------------------------------------------------------- world
    def _build_world(self) -> None:
        """An empty world with this config's physics, then the robot (the ground comes after
        the spawn height is known)."""
        c = self._client
        pb.resetSimulation(physicsClientId=c)
        pb.setGravity(0.0, 0.0, -C.GRAVITY, physicsClientId=c)
        # numSubSteps 0: one Bullet step per stepSimulation; sorted contact pairs: the same
        # call sequence gives the same trajectory.
        pb.setPhysicsEngineParameter(fixedTimeStep=self.config.physics_dt, numSubSteps=0,
                                     deterministicOverlappingPairs=1, physicsClientId=c)
        self._robot = self._ground = -1  # resetSimulation removed both
        self._load_robot()

    def _load_robot(self) -> None:
        """Load the robot with the current payload, set its dynamics and index maps."""
        c = self._client
        if self._robot >= 0:
            pb.removeBody(self._robot, physicsClientId=c)
        mass, offset = self._payload
        urdf, self._frames = model.loadable_urdf(mass, offset, self.config.scene.payload_half_size_m)
        robot = self._robot = model.load_robot(c, urdf)
        links = {pb.getJointInfo(robot, j, physicsClientId=c)[12].decode(): j
                 for j in range(pb.getNumJoints(robot, physicsClientId=c))}
        links[BASE_LINK] = -1
        self._joint_ids = [links[name.removesuffix("_joint")] for name in C.JOINT_NAMES]
        self._calf_ids = [links[f"{leg}_calf"] for leg in C.LEG_NAMES]
        self._foot_offsets = [self._frames[f"{leg}_foot"].offset for leg in C.LEG_NAMES]
        self._imu_quat = rotation_matrix_to_quaternion(self._frames["imu"].rotation)  # imu in base, w-x-y-z
        for link in links.values():
            pb.changeDynamics(robot, link, lateralFriction=1.0, spinningFriction=0.0, rollingFriction=0.0,
                              restitution=0.0, linearDamping=0.0, angularDamping=0.0, physicsClientId=c)
        damping = self.config.scene.joint_damping
        friction = []
        for j in self._joint_ids:
            info = pb.getJointInfo(robot, j, physicsClientId=c)
            friction.append(info[7])  # the URDF's <dynamics friction>, N m
            # PyBullet clamps joint speeds (default 100 rad/s); above the divergence limit,
            # so that a diverging state is seen, not hidden.
            pb.changeDynamics(robot, j, maxJointVelocity=2.0 * self.config.divergence_qvel_limit,
                              physicsClientId=c)
            if damping is not None:
                pb.changeDynamics(robot, j, jointDamping=float(damping), physicsClientId=c)
        pb.setJointMotorControlArray(robot, self._joint_ids, pb.VELOCITY_CONTROL, targetVelocities=[0.0] * 12,
                                     forces=friction, physicsClientId=c)
        dyn = pb.getDynamicsInfo(robot, -1, physicsClientId=c)
        # The base's inertial frame in its link frame (PyBullet's base pose is that frame).
        self._com_offset = np.array(dyn[3], dtype=float)
        self._com_quat = _wxyz(dyn[4])
        self._mass = float(sum(pb.getDynamicsInfo(robot, link, physicsClientId=c)[0] for link in links.values()))

    # ------------------------------------------------------------ engine hooks
    def _restore_scene(self) -> None:
        scene_cfg = self.config.scene
        self._payload = (float(scene_cfg.payload_mass_kg), np.asarray(scene_cfg.payload_offset_base, dtype=float))
        self._friction = float(scene_cfg.terrain.friction)

    def _depth_below_level_base(self, joints: np.ndarray) -> float:
        # Measured against a temporary plane z = 0 with the base 1 m above it, level.
        c = self._client
        plane = pb.createMultiBody(0.0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c),
                                   physicsClientId=c)
        try:
            self._set_pose(np.array([0.0, 0.0, 1.0]), np.array([1.0, 0.0, 0.0, 0.0]), joints)
            points = pb.getClosestPoints(self._robot, plane, _QUERY_DISTANCE_M, physicsClientId=c)
        finally:
            pb.removeBody(plane, physicsClientId=c)
        return 1.0 - min(point[8] for point in points)  # contactDistance: the gap to the plane

    def _place_robot(self) -> None:
        self._build_world()
        pos, quat, joints = self._spawn_pose()
        terrain = dataclasses.replace(self.config.scene.terrain, friction=self._friction)
        self._ground = model.build_ground(self._client, terrain)
        self._set_pose(pos, quat, joints)
        self._tau = np.zeros(12)
        self._read_physics_state()
        self._settle_differences()

    def _set_pose(self, pos: np.ndarray, quat: np.ndarray, joints: np.ndarray,
                  lin_vel=(0.0, 0.0, 0.0), ang_vel=(0.0, 0.0, 0.0), joint_vel=None) -> None:
        """Base link frame at ``pos`` / ``quat`` (w-x-y-z) with velocities (world, of the base's
        centre of mass), joints at ``joints`` / ``joint_vel`` (12,)."""
        c = self._client
        com_pos = pos + quaternion_to_rotation_matrix(quat) @ self._com_offset
        com_quat = _quat_mul(quat, self._com_quat)
        pb.resetBasePositionAndOrientation(self._robot, com_pos.tolist(), model.xyzw(com_quat), physicsClientId=c)
        pb.resetBaseVelocity(self._robot, list(lin_vel), list(ang_vel), physicsClientId=c)
        velocities = np.zeros(12) if joint_vel is None else joint_vel
        for j, q, dq in zip(self._joint_ids, joints, velocities):
            pb.resetJointState(self._robot, j, float(q), float(dq), physicsClientId=c)

    def _read_physics_state(self) -> None:
        """Cache the state after a step (or a placement): joints, base link pose, velocities."""
        c, robot = self._client, self._robot
        states = pb.getJointStates(robot, self._joint_ids, physicsClientId=c)
        self._q = np.array([s[0] for s in states])
        self._dq = np.array([s[1] for s in states])
        com_pos, com_xyzw = pb.getBasePositionAndOrientation(robot, physicsClientId=c)
        lin, ang = pb.getBaseVelocity(robot, physicsClientId=c)
        self._com_pos = np.array(com_pos)
        self._com_lin = np.array(lin)
        self._ang_world = np.array(ang)
        self._quat = _quat_mul(_wxyz(com_xyzw), _quat_conj(self._com_quat))  # base link, w-x-y-z
        self._rot = quaternion_to_rotation_matrix(self._quat)
        self._pos = self._com_pos - self._rot @ self._com_offset

    def _point_velocity(self, point_world: np.ndarray) -> np.ndarray:
        """World velocity (3,) of a point fixed to the base, m/s."""
        return self._com_lin + _cross(self._ang_world, point_world - self._com_pos)

    def _imu(self) -> tuple[np.ndarray, np.ndarray]:
        """(IMU rotation world <- imu (3, 3), IMU point velocity world (3,))."""
        imu = self._frames["imu"]
        return self._rot @ imu.rotation, self._point_velocity(self._pos + self._rot @ imu.offset)

    def _settle_differences(self) -> None:
        """Make the finite differences of the next readings start from the current state."""
        self._dq_before = self._dq.copy()
        self._imu_vel_before = self._imu()[1]

    def _joint_state(self) -> tuple[np.ndarray, np.ndarray]:
        return self._q, self._dq

    def _set_base_wrench(self, wrench_world: np.ndarray) -> None:
        self._wrench = np.array(wrench_world, dtype=float)

    def _base_quaternion(self) -> np.ndarray:
        return self._quat

    def _physics_step(self, tau: np.ndarray) -> None:
        c, robot = self._client, self._robot
        pb.setJointMotorControlArray(robot, self._joint_ids, pb.TORQUE_CONTROL, forces=tau.tolist(),
                                     physicsClientId=c)
        if self._wrench.any():
            # External forces last one step in PyBullet: applied again before each.
            pb.applyExternalForce(robot, -1, self._wrench[:3].tolist(), self._com_pos.tolist(), pb.WORLD_FRAME,
                                  physicsClientId=c)
            pb.applyExternalTorque(robot, -1, self._wrench[3:].tolist(), pb.WORLD_FRAME, physicsClientId=c)
        dq_before, imu_vel_before = self._dq, self._imu()[1]
        pb.stepSimulation(physicsClientId=c)
        self._tau = np.array(tau, dtype=float)
        self._read_physics_state()
        self._dq_before, self._imu_vel_before = dq_before, imu_vel_before

    def _diverged(self) -> bool:
        limit = self.config.divergence_qvel_limit
        values = np.concatenate([self._dq, self._com_lin, self._ang_world])
        # NaN fails every comparison: test "not <=".
        return not (np.all(np.abs(values) <= limit) and np.all(np.isfinite(self._pos)))

    def _sync_clock(self) -> None:
        pass  # PyBullet's world has no clock the bridge uses: the tick count is the clock

    def _raw_readings(self) -> RawReadings:
        dt = self.config.physics_dt
        rot_imu, imu_vel = self._imu()
        acc_world = (imu_vel - self._imu_vel_before) / dt
        return RawReadings(
            q=self._q.copy(),
            dq=self._dq.copy(),
            ddq=(self._dq - self._dq_before) / dt,
            tau=self._tau.copy(),
            quaternion=_quat_mul(self._quat, self._imu_quat),
            gyroscope=rot_imu.T @ self._ang_world,
            # Specific force: what an accelerometer reads, a - g (g = -9.81 z): +9.81 z at rest.
            accelerometer=rot_imu.T @ (acc_world + np.array([0.0, 0.0, C.GRAVITY])),
            foot_force=self._foot_forces(),
        )

    def _contacts(self) -> list:
        """The robot-ground contacts of the last physics step (PyBullet's contact tuples)."""
        return pb.getContactPoints(bodyA=self._robot, bodyB=self._ground, physicsClientId=self._client)

    def _foot_forces(self) -> np.ndarray:
        contacts = self._contacts()
        forces = np.zeros(4)
        if not contacts:
            return forces
        frames = pb.getLinkStates(self._robot, self._calf_ids, computeForwardKinematics=1,
                                  physicsClientId=self._client)
        feet = [np.array(f[4]) + quaternion_to_rotation_matrix(_wxyz(f[5])) @ offset
                for f, offset in zip(frames, self._foot_offsets)]
        for contact in contacts:
            link, on_robot, normal_force = contact[3], np.array(contact[5]), contact[9]
            if link in self._calf_ids:
                leg = self._calf_ids.index(link)
                if np.linalg.norm(on_robot - feet[leg]) <= FOOT_TOUCH_RADIUS_M:
                    forces[leg] += normal_force
        return forces

    # ------------------------------------------------------------------ state
    def ground_truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return self._pos.copy(), self._quat.copy(), self._point_velocity(self._pos), self._rot.T @ self._ang_world

    def ground_penetration_m(self) -> float:
        return max([0.0] + [-float(contact[8]) for contact in self._contacts()])

    @property
    def total_mass(self) -> float:
        return self._mass

    # ------------------------------------------------------------ disturbances
    @property
    def payload_offset_base(self) -> np.ndarray:
        return self._payload[1].copy()

    def set_payload(self, mass_kg: float, offset_base=(0.0, 0.0, 0.0)) -> None:
        """Weld a payload of ``mass_kg`` kg with its CoM at ``offset_base`` (base frame, m): the
        robot is loaded again with it and put back in its state (pose, velocities, joints)."""
        offset = np.asarray(offset_base, dtype=float)
        if not (math.isfinite(mass_kg) and mass_kg >= 0) or offset.shape != (3,) or not np.all(np.isfinite(offset)):
            raise ValueError(f"bad payload mass {mass_kg} / offset {offset_base}")
        pos, quat, q, dq = self._pos.copy(), self._quat.copy(), self._q.copy(), self._dq.copy()
        lin, ang = self._com_lin.copy(), self._ang_world.copy()
        self._payload = (float(mass_kg), offset)
        self._load_robot()
        # The base link's own inertial is unchanged, so its CoM velocity carries over as is.
        self._set_pose(pos, quat, q, lin, ang, dq)
        self._read_physics_state()
        self._state_cache = None

    def set_friction(self, mu: float) -> None:
        if not (math.isfinite(mu) and mu > 0):
            raise ValueError(f"friction must be finite and > 0, got {mu}")
        self._friction = float(mu)
        pb.changeDynamics(self._ground, -1, lateralFriction=self._friction, physicsClientId=self._client)
        self._state_cache = None

