"""The generated URDF against the MJCF it comes from: pinocchio loads it, and masses, joint
limits, the centre of mass and the foot positions agree with MuJoCo's model of the MJCF."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from go2_common import constants as C
from go2_common.scene import GO2_MJCF_PATH
from go2_common.urdf import BASE_LINK, GO2_URDF_PATH, go2_urdf


@pytest.fixture(scope="module")
def mj():
    return mujoco.MjModel.from_xml_path(str(GO2_MJCF_PATH))


@pytest.fixture(scope="module")
def urdf_model():
    return pin.buildModelFromXML(go2_urdf(), pin.JointModelFreeFlyer())


def test_the_committed_urdf_is_current():
    assert GO2_URDF_PATH.read_text() == go2_urdf(), (
        "model/go2.urdf is stale: python3 -m go2_common.urdf > src/go2_common/go2_common/model/go2.urdf")


def test_mass_and_joint_limits_equal_the_mjcf(mj, urdf_model):
    mjcf_mass = float(mj.body_mass.sum())
    assert mjcf_mass == pytest.approx(15.206408, abs=1e-9)  # the sum written in go2.xml
    assert sum(inertia.mass for inertia in urdf_model.inertias) == pytest.approx(mjcf_mass, rel=1e-12)
    for name in C.JOINT_NAMES:
        j = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
        idx = urdf_model.joints[urdf_model.getJointId(name)].idx_q
        assert urdf_model.lowerPositionLimit[idx] == pytest.approx(mj.jnt_range[j, 0])
        assert urdf_model.upperPositionLimit[idx] == pytest.approx(mj.jnt_range[j, 1])
        assert urdf_model.effortLimit[idx - 1] == pytest.approx(C.TORQUE_LIMITS[C.JOINT_NAMES.index(name)])


def _mujoco_pose(mj, q_joints):
    data = mujoco.MjData(mj)
    data.qpos[:7] = [0.1, -0.2, 0.35, np.cos(np.pi / 8), 0.0, 0.0, np.sin(np.pi / 8)]  # 45 deg about z
    data.qpos[7:19] = q_joints
    mujoco.mj_kinematics(mj, data)
    mujoco.mj_comPos(mj, data)
    return data


def test_feet_and_centre_of_mass_match_mujoco(mj, urdf_model):
    data_pin = urdf_model.createData()
    rng = np.random.default_rng(11)
    for _ in range(5):
        q_joints = rng.uniform(C.JOINT_LOWER_LIMITS, C.JOINT_UPPER_LIMITS)
        d = _mujoco_pose(mj, q_joints)
        q = np.zeros(urdf_model.nq)
        q[:3] = d.qpos[:3]
        q[3:7] = [*d.qpos[4:7], d.qpos[3]]  # pinocchio: x y z w
        for name, value in zip(C.JOINT_NAMES, q_joints):
            q[urdf_model.joints[urdf_model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(urdf_model, data_pin, q)
        for leg in C.LEG_NAMES:
            site = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot")
            foot = data_pin.oMf[urdf_model.getFrameId(f"{leg}_foot")].translation
            np.testing.assert_allclose(foot, d.site_xpos[site], atol=1e-9)
        base = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "base")
        np.testing.assert_allclose(pin.centerOfMass(urdf_model, data_pin, q), d.subtree_com[base], atol=1e-9)
    assert urdf_model.existFrame(BASE_LINK) and urdf_model.existFrame("imu")
