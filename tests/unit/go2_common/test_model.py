"""The Go2 MJCF: mass, joint order, ranges, keyframe and leg geometry vs. constants."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from go2_common import constants as C
from go2_common.mujoco_indexing import actuator_name, build_indices
from go2_common.scene import GO2_MJCF_PATH


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(GO2_MJCF_PATH))


def test_total_mass_from_xml_text_matches_compiled_model(model):
    # Independent of MuJoCo: add the mass attribute of every <inertial> in the file.
    root = ET.parse(GO2_MJCF_PATH).getroot()
    masses = {body.get("name"): float(body.find("inertial").get("mass")) for body in root.iter("body")}
    xml_total = sum(masses.values())
    assert masses["base"] == pytest.approx(6.921)
    assert len(masses) == 13  # base + 4 x (hip, thigh, calf)
    assert 15.0 <= xml_total <= 15.3
    assert float(np.sum(model.body_mass)) == pytest.approx(xml_total, abs=1e-9)


def test_joint_order_in_qpos_is_motor_order(model):
    qpos_order = [None] * model.nq
    for j in range(model.njnt):
        qpos_order[model.jnt_qposadr[j]] = model.joint(j).name
    assert tuple(qpos_order[7:19]) == C.JOINT_NAMES
    ix = build_indices(model)
    np.testing.assert_array_equal(ix.joint_qpos_adr, np.arange(7, 19))
    np.testing.assert_array_equal(ix.joint_qvel_adr, np.arange(6, 18))
    assert [model.actuator(i).name for i in ix.actuator_ids] == [actuator_name(n) for n in C.JOINT_NAMES]
    # Each motor drives its own joint with gear 1.
    np.testing.assert_array_equal(model.actuator_trnid[ix.actuator_ids, 0], ix.joint_ids)
    np.testing.assert_array_equal(model.actuator_gear[ix.actuator_ids, 0], np.ones(12))
    assert model.jnt_type[model.body_jntadr[ix.base_body_id]] == mujoco.mjtJoint.mjJNT_FREE


def test_joint_ranges_and_torque_limits_equal_constants(model):
    ix = build_indices(model)
    assert np.all(model.jnt_limited[ix.joint_ids])
    np.testing.assert_allclose(model.jnt_range[ix.joint_ids, 0], C.JOINT_LOWER_LIMITS, atol=1e-12)
    np.testing.assert_allclose(model.jnt_range[ix.joint_ids, 1], C.JOINT_UPPER_LIMITS, atol=1e-12)
    np.testing.assert_allclose(model.actuator_ctrlrange[ix.actuator_ids, 1], C.TORQUE_LIMITS, atol=1e-12)
    np.testing.assert_allclose(model.actuator_ctrlrange[ix.actuator_ids, 0], -C.TORQUE_LIMITS, atol=1e-12)


def test_joint_damping_and_friction_equal_constants(model):
    ix = build_indices(model)
    np.testing.assert_allclose(model.dof_damping[ix.joint_qvel_adr], C.JOINT_DAMPING, atol=1e-12)
    np.testing.assert_allclose(model.dof_frictionloss[ix.joint_qvel_adr], C.JOINT_FRICTION_LOSS, atol=1e-12)


def test_collision_geometry_is_primitive_with_foot_spheres(model):
    assert model.nmesh == 0
    ix = build_indices(model)
    for g in ix.foot_geom_ids:
        assert model.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert model.geom_size[g, 0] == pytest.approx(C.FOOT_RADIUS)
    assert [model.geom(g).name for g in ix.foot_geom_ids] == list(C.FOOT_NAMES)


def test_sensors_are_in_motor_order(model):
    ix = build_indices(model)
    for adrs, suffix in ((ix.sensor_joint_pos, "pos"), (ix.sensor_joint_vel, "vel"), (ix.sensor_joint_torque, "torque")):
        names = [next(model.sensor(s).name for s in range(model.nsensor) if model.sensor_adr[s] == a) for a in adrs]
        assert names == [f"{n}_{suffix}" for n in C.JOINT_NAMES]
    assert ix.sensor_imu_quat.stop - ix.sensor_imu_quat.start == 4
    assert len(ix.sensor_foot_force) == 4


def _hand_computed_feet_base(q: np.ndarray) -> np.ndarray:
    """Foot centres (4, 3) in the base frame from the leg geometry, hip angle 0 on each leg.

    Foot = hip joint + (0, side * thigh offset, 0) + sagittal two-link chain rotating
    about y: a link of length L at angle a points to (-L sin a, 0, -L cos a).
    """
    feet = np.zeros((4, 3))
    for leg in range(4):
        hip, thigh, calf = q[3 * leg : 3 * leg + 3]
        assert hip == 0.0
        feet[leg] = C.HIP_POSITIONS_BASE[leg] + [0.0, C.LEG_SIDE_SIGN[leg] * C.THIGH_OFFSET_Y, 0.0]
        feet[leg, 0] += -C.THIGH_LENGTH * math.sin(thigh) - C.CALF_LENGTH * math.sin(thigh + calf)
        feet[leg, 2] += -C.THIGH_LENGTH * math.cos(thigh) - C.CALF_LENGTH * math.cos(thigh + calf)
    return feet


def test_home_keyframe_stands_on_the_ground_at_the_default_pose(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    ix = build_indices(model)
    np.testing.assert_array_equal(data.qpos[ix.joint_qpos_adr], C.DEFAULT_JOINT_POSITIONS)
    np.testing.assert_array_equal(data.qpos[3:7], [1.0, 0.0, 0.0, 0.0])
    feet_world = data.geom_xpos[ix.foot_geom_ids]
    # Foot sphere bottoms within 2 mm of z = 0.
    assert np.all(np.abs(feet_world[:, 2] - C.FOOT_RADIUS) < 0.002)
    # Base level, so base frame = world frame shifted by the base position.
    expected = data.qpos[0:3] + _hand_computed_feet_base(C.DEFAULT_JOINT_POSITIONS)
    np.testing.assert_allclose(feet_world, expected, atol=1e-6)
    # Foot sites (touch zones / foot frames) coincide with the foot spheres.
    np.testing.assert_allclose(data.site_xpos[ix.foot_site_ids], feet_world, atol=1e-12)
