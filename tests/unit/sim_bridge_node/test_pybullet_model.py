"""The Go2 as PyBullet loads it (sim_bridge_node.pybullet_model) against the MJCF as MuJoCo compiles it.

Both engines are put in the same poses and compared element by element in the world
frame: link masses, centres of mass and inertia tensors, joint axes, limits, damping and
friction, the joint-space mass matrix (MuJoCo's minus its armature, which PyBullet lacks),
and the foot and IMU points.  The numbers on the MuJoCo side come from go2.xml alone.
PyBullet's API passes link poses in single precision (~1e-7 rad), hence the tolerances.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

pb = pytest.importorskip("pybullet", reason="the PyBullet engine needs pybullet (requirements/base.lock)")

from go2_common import constants as C  # noqa: E402
from go2_common.rotations import quaternion_to_rotation_matrix  # noqa: E402
from go2_common.scene import GO2_MJCF_PATH  # noqa: E402
from go2_common.urdf import BASE_LINK  # noqa: E402
from sim_bridge_node import pybullet_model  # noqa: E402
from sim_bridge_node.pybullet_sim import FOOT_TOUCH_RADIUS_M  # noqa: E402

MJCF_TOTAL_MASS = 15.206408  # kg, the sum written in go2.xml


def _rot_xyzw(quat_xyzw) -> np.ndarray:
    x, y, z, w = quat_xyzw
    return quaternion_to_rotation_matrix(np.array([w, x, y, z]))


@pytest.fixture(scope="module")
def mj():
    return mujoco.MjModel.from_xml_path(str(GO2_MJCF_PATH))


@pytest.fixture(scope="module")
def bullet():
    """(client, robot, {link name: PyBullet link index}, frame links) of the loadable URDF."""
    client = pb.connect(pb.DIRECT)
    urdf, frames = pybullet_model.loadable_urdf()
    robot = pybullet_model.load_robot(client, urdf)
    links = {pb.getJointInfo(robot, j, physicsClientId=client)[12].decode(): j
             for j in range(pb.getNumJoints(robot, physicsClientId=client))}
    links[BASE_LINK] = -1
    yield client, robot, links, frames
    pb.disconnect(physicsClientId=client)


def _poses(n: int = 4):
    rng = np.random.default_rng(5)
    for _ in range(n):
        half = rng.uniform(-np.pi, np.pi) / 2
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        quat = np.r_[np.cos(half), np.sin(half) * axis]  # w-x-y-z, any orientation
        yield rng.uniform(-1, 1, 3), quat, rng.uniform(C.JOINT_LOWER_LIMITS, C.JOINT_UPPER_LIMITS)


def _pose_both(mj, data, bullet, pos, quat, q):
    """Put MuJoCo's model and PyBullet's robot in the same pose (base link frame ``pos``,
    ``quat`` w-x-y-z; joints ``q`` in motor order)."""
    client, robot, links, _ = bullet
    data.qpos[:3], data.qpos[3:7], data.qpos[7:19] = pos, quat, q
    mujoco.mj_forward(mj, data)
    # PyBullet's base pose is its inertial frame: base link frame * local inertial frame.
    dyn = pb.getDynamicsInfo(robot, -1, physicsClientId=client)
    com = pos + quaternion_to_rotation_matrix(quat) @ np.array(dyn[3])
    orn = pb.multiplyTransforms([0, 0, 0], [*quat[1:], quat[0]], [0, 0, 0], dyn[4])[1]
    pb.resetBasePositionAndOrientation(robot, com.tolist(), orn, physicsClientId=client)
    for name, value in zip(C.JOINT_NAMES, q):
        pb.resetJointState(robot, links[name.removesuffix("_joint")], float(value), physicsClientId=client)


def _com_frame(bullet, link: int):
    """(CoM position world (3,), inertial frame rotation world <- inertial (3, 3)) of a link."""
    client, robot, _, _ = bullet
    if link == -1:
        pos, orn = pb.getBasePositionAndOrientation(robot, physicsClientId=client)
    else:
        pos, orn = pb.getLinkState(robot, link, computeForwardKinematics=1, physicsClientId=client)[:2]
    return np.array(pos), _rot_xyzw(orn)


def test_the_frame_only_links_are_gone_and_the_mass_is_the_mjcf_s(mj, bullet):
    client, robot, links, frames = bullet
    # PyBullet would give each of the 5 frame links 1 kg: they are not loaded.
    assert set(frames) == {*C.FOOT_NAMES, "imu"}
    assert not set(frames) & set(links)
    masses = {name: pb.getDynamicsInfo(robot, i, physicsClientId=client)[0] for name, i in links.items()}
    assert sum(masses.values()) == pytest.approx(MJCF_TOTAL_MASS, abs=1e-9)
    assert float(mj.body_mass.sum()) == pytest.approx(MJCF_TOTAL_MASS, abs=1e-9)
    for name, mass in masses.items():
        body = "base" if name == BASE_LINK else name
        assert mass == pytest.approx(mj.body(body).mass[0], abs=1e-12), name


def test_centres_of_mass_and_inertia_tensors_match_the_mjcf_in_any_pose(mj, bullet):
    """World-frame CoM and inertia tensor of every link: R diag(I) R^T of PyBullet's inertial
    frame against MuJoCo's body inertial frame.  Without URDF_USE_INERTIA_FROM_FILE PyBullet
    would have made the trunk's 0.107 / 0.098 / 0.024 kg m^2 into 0.170 / 0.179 / 0.023."""
    client, robot, links, _ = bullet
    data = mujoco.MjData(mj)
    for pos, quat, q in _poses():
        _pose_both(mj, data, bullet, pos, quat, q)
        for name, link in links.items():
            body = mj.body("base" if name == BASE_LINK else name).id
            com, rot = _com_frame(bullet, link)
            diag = np.array(pb.getDynamicsInfo(robot, link, physicsClientId=client)[2])
            mj_rot = data.ximat[body].reshape(3, 3)
            np.testing.assert_allclose(com, data.xipos[body], atol=1e-7, err_msg=name)
            np.testing.assert_allclose(rot @ np.diag(diag) @ rot.T, mj_rot @ np.diag(mj.body_inertia[body]) @ mj_rot.T,
                                       atol=1e-7, err_msg=name)


def test_joint_axes_limits_damping_and_friction_match_the_mjcf(mj, bullet):
    client, robot, links, _ = bullet
    data = mujoco.MjData(mj)
    for pos, quat, q in _poses():
        _pose_both(mj, data, bullet, pos, quat, q)
        for name in C.JOINT_NAMES:
            link = links[name.removesuffix("_joint")]
            axis_local = np.array(pb.getJointInfo(robot, link, physicsClientId=client)[13])  # in the inertial frame
            np.testing.assert_allclose(_com_frame(bullet, link)[1] @ axis_local, data.xaxis[mj.joint(name).id],
                                       atol=1e-6, err_msg=name)
    for i, name in enumerate(C.JOINT_NAMES):
        info = pb.getJointInfo(robot, links[name.removesuffix("_joint")], physicsClientId=client)
        joint = mj.joint(name)
        assert info[2] == pb.JOINT_REVOLUTE
        assert (info[8], info[9]) == pytest.approx(tuple(joint.range), abs=1e-12), name
        assert info[10] == pytest.approx(C.TORQUE_LIMITS[i])  # effort
        assert info[10] == pytest.approx(mj.actuator(name.removesuffix("_joint") + "_motor").ctrlrange[1])
        assert info[11] == pytest.approx(C.JOINT_VELOCITY_LIMIT)
        assert info[6] == pytest.approx(mj.dof_damping[joint.dofadr[0]])  # 2 N m s/rad
        assert info[7] == pytest.approx(mj.dof_frictionloss[joint.dofadr[0]])  # 0.2 N m


def test_the_joint_space_mass_matrix_is_mujoco_s_without_the_armature(mj, bullet):
    """The 12 x 12 joint block of the mass matrix (independent of how the free base is
    parametrised) sums masses, inertias, axes and offsets of every link: PyBullet's equals
    MuJoCo's minus the MJCF's armature (0.01 kg m^2 on each leg joint's diagonal)."""
    client, robot, links, _ = bullet
    data = mujoco.MjData(mj)
    order = np.argsort([links[name.removesuffix("_joint")] for name in C.JOINT_NAMES])  # PyBullet's dof order
    armature = mj.dof_armature[6:]
    np.testing.assert_allclose(armature, 0.01)
    for pos, quat, q in _poses():
        _pose_both(mj, data, bullet, pos, quat, q)
        full = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, full)
        in_pybullet_order = q[order].tolist()
        bullet_m = np.array(pb.calculateMassMatrix(robot, in_pybullet_order, physicsClientId=client))[6:, 6:]
        back = np.argsort(order)  # PyBullet dof -> motor order
        np.testing.assert_allclose(bullet_m[np.ix_(back, back)], full[6:, 6:] - np.diag(armature), atol=1e-9)


def test_foot_and_imu_frames_are_the_mjcf_sites(mj):
    _, frames = pybullet_model.loadable_urdf()
    for name, frame in frames.items():
        site = mj.site(name)
        assert frame.parent == (BASE_LINK if name == "imu" else name.replace("_foot", "_calf"))
        np.testing.assert_allclose(frame.offset, site.pos, atol=1e-12)
        np.testing.assert_allclose(frame.rotation, np.eye(3), atol=1e-12)  # the sites are unrotated
    assert FOOT_TOUCH_RADIUS_M == pytest.approx(mj.site("FR_foot").size[0])


def test_a_payload_is_a_fixed_box_link_at_its_offset(bullet):
    client = pb.connect(pb.DIRECT)
    try:
        urdf, _ = pybullet_model.loadable_urdf(3.0, (0.05, -0.02, 0.06), (0.1, 0.05, 0.02))
        robot = pybullet_model.load_robot(client, urdf)
        link = pb.getNumJoints(robot, physicsClientId=client) - 1
        info = pb.getJointInfo(robot, link, physicsClientId=client)
        assert info[12].decode() == pybullet_model.PAYLOAD_LINK and info[2] == pb.JOINT_FIXED
        dyn = pb.getDynamicsInfo(robot, link, physicsClientId=client)
        # A solid box: I_xx = m (b^2 + c^2) / 3 with half extents a, b, c.
        assert dyn[0] == pytest.approx(3.0)
        np.testing.assert_allclose(dyn[2], [3.0 * (0.05**2 + 0.02**2) / 3, 3.0 * (0.1**2 + 0.02**2) / 3,
                                            3.0 * (0.1**2 + 0.05**2) / 3], rtol=1e-12)
        # Base link frame at the world origin, level: the payload's CoM at its offset.
        com = pb.getLinkState(robot, link, computeForwardKinematics=1, physicsClientId=client)[0]
        np.testing.assert_allclose(com, [0.05, -0.02, 0.06], atol=1e-9)
        total = sum(pb.getDynamicsInfo(robot, i, physicsClientId=client)[0] for i in range(-1, link + 1))
        assert total == pytest.approx(MJCF_TOTAL_MASS + 3.0, abs=1e-9)
    finally:
        pb.disconnect(physicsClientId=client)
