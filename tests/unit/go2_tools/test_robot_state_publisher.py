"""The robot_state_publisher stand-in's transforms against pinocchio's kinematics of the URDF."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from go2_common import constants as C
from go2_common.rotations import quaternion_to_rotation_matrix
from go2_common.urdf import BASE_LINK, go2_urdf
from go2_tools.robot_state_publisher import JointTransforms, UrdfError


def _chain_to(transforms: JointTransforms, link: str, angles: dict) -> np.ndarray:
    """Homogeneous pose of ``link`` in base_link, composing the published transforms."""
    by_child = {j.child: j for j in transforms.joints}
    pose = np.eye(4)
    while link != BASE_LINK:
        joint = by_child[link]
        xyz, quat = transforms.transform(joint, angles.get(joint.name, 0.0))
        step = np.eye(4)
        step[:3, :3], step[:3, 3] = quaternion_to_rotation_matrix(quat), xyz
        pose = step @ pose
        link = joint.parent
    return pose


def test_feet_from_the_published_transforms_match_pinocchio():
    urdf = go2_urdf()
    transforms = JointTransforms(urdf)
    assert len(transforms.moving) == 12 and {j.child for j in transforms.fixed} >= {"FR_foot", "imu"}
    model = pin.buildModelFromXML(urdf)
    data = model.createData()
    rng = np.random.default_rng(5)
    for _ in range(5):
        angles = dict(zip(C.JOINT_NAMES, rng.uniform(C.JOINT_LOWER_LIMITS, C.JOINT_UPPER_LIMITS)))
        q = np.zeros(model.nq)
        for name, value in angles.items():
            q[model.joints[model.getJointId(name)].idx_q] = value
        pin.framesForwardKinematics(model, data, q)
        for leg in C.LEG_NAMES:
            expected = data.oMf[model.getFrameId(f"{leg}_foot")]
            pose = _chain_to(transforms, f"{leg}_foot", angles)
            np.testing.assert_allclose(pose[:3, 3], expected.translation, atol=1e-12)
            np.testing.assert_allclose(pose[:3, :3], expected.rotation, atol=1e-12)


def test_joint_states_with_other_or_nan_joints_are_filtered():
    transforms = JointTransforms(go2_urdf())
    out = transforms.moving_transforms(["FR_hip_joint", "not_a_joint", "FL_calf_joint"], [0.1, 1.0, float("nan")])
    assert [joint.name for joint, _, _ in out] == ["FR_hip_joint"]


@pytest.mark.parametrize("urdf, message", [
    ("<robot", "not valid XML"),
    ("<model/>", "not <robot>"),
    ('<robot><joint name="j" type="prismatic"><parent link="a"/><child link="b"/></joint></robot>',
     "not supported"),
    ('<robot><joint name="j" type="revolute"><parent link="a"/><child link="b"/>'
     '<axis xyz="0 0 0"/></joint></robot>', "zero rotation axis"),
    ('<robot><joint name="j" type="fixed"><parent link="a"/><child link="b"/>'
     '<origin xyz="0 nan 0"/></joint></robot>', "finite"),
])
def test_unusable_urdfs_are_rejected_with_the_reason(urdf, message):
    with pytest.raises(UrdfError, match=message):
        JointTransforms(urdf)
