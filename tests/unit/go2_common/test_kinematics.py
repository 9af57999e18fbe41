"""Tests of go2_common.leg_kinematics (analytic) and go2_common.kinematics (pinocchio).

Reference numbers are computed independently of the code under test: central
finite differences, hand geometry (planar 2-link leg, moments about joint axes),
MuJoCo (mj_kinematics, mj_applyFT, a fixed-base simulation with contacts) on the
same MJCF, and the body masses parsed from the XML text.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from go2_common import constants as C
from go2_common import leg_kinematics as lk
from go2_common.kinematics import (
    Go2Model,
    default_model_path,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
)
from go2_common.rotations import quaternion_to_rotation_matrix as quat_wxyz_to_rotation_matrix

L1, L2, L3 = C.THIGH_OFFSET_Y, C.THIGH_LENGTH, C.CALF_LENGTH


# ----------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def go2() -> Go2Model:
    return Go2Model()


@pytest.fixture(scope="module")
def mj_model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(default_model_path()))


def random_joint_configs(rng: np.random.Generator, n: int, margin: float = 0.0) -> np.ndarray:
    """(n, 12) joint angles uniformly within the joint limits."""
    return rng.uniform(C.JOINT_LOWER_LIMITS + margin, C.JOINT_UPPER_LIMITS - margin, size=(n, 12))


def random_quat_wxyz(rng: np.random.Generator) -> np.ndarray:
    quat = rng.normal(size=4)
    return quat / np.linalg.norm(quat)


def mujoco_qpos(mj_model, base_pos, base_quat_wxyz, q) -> np.ndarray:
    """MuJoCo qpos from base pose and motor-order joints, mapped by joint name."""
    qpos = np.zeros(mj_model.nq)
    free = mj_model.joint("base_free").qposadr[0] if _has_joint(mj_model, "base_free") else 0
    qpos[free : free + 3] = base_pos
    qpos[free + 3 : free + 7] = base_quat_wxyz
    for i, name in enumerate(C.JOINT_NAMES):
        qpos[mj_model.joint(name).qposadr[0]] = q[i]
    return qpos


def _has_joint(mj_model, name: str) -> bool:
    return mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_JOINT, name) >= 0


def hand_foot_position(leg: int, q_leg) -> np.ndarray:
    """Foot centre by chaining the elementary rotations/translations (independent of lk)."""

    def rot_x(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])

    def rot_y(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])

    side = C.LEG_SIDE_SIGN[leg]
    hip = np.array([C.LEG_FORE_SIGN[leg] * C.HIP_OFFSET_X, side * C.HIP_OFFSET_Y, 0.0])
    r_hip, r_thigh, r_calf = rot_x(q_leg[0]), rot_y(q_leg[1]), rot_y(q_leg[2])
    thigh = hip + r_hip @ np.array([0.0, side * L1, 0.0])
    calf = thigh + r_hip @ r_thigh @ np.array([0.0, 0.0, -L2])
    return calf + r_hip @ r_thigh @ r_calf @ np.array([0.0, 0.0, -L3])


# ------------------------------------------------------- analytic FK by hand
def test_foot_positions_at_zero_pose_by_hand(go2):
    expected = np.array(
        [
            [0.1934, -(0.0465 + 0.0955), -0.426],
            [0.1934, +(0.0465 + 0.0955), -0.426],
            [-0.1934, -(0.0465 + 0.0955), -0.426],
            [-0.1934, +(0.0465 + 0.0955), -0.426],
        ]
    )
    np.testing.assert_allclose(lk.foot_positions_base(np.zeros(12)), expected, atol=1e-12)
    np.testing.assert_allclose(go2.foot_positions_base(np.zeros(12)), expected, atol=1e-12)
    for leg in range(4):
        np.testing.assert_allclose(lk.leg_forward_kinematics(leg, np.zeros(3)), expected[leg], atol=1e-12)


def test_foot_positions_at_default_pose_by_hand(go2):
    # Planar 2-link: thigh 0.8 rad, calf -1.5 rad -> calf absolute angle -0.7 rad.
    x_off = -0.213 * (math.sin(0.8) + math.sin(-0.7))  # -0.015566 m
    z = -0.213 * (math.cos(0.8) + math.cos(-0.7))  # -0.311310 m
    p = lk.foot_positions_base(C.DEFAULT_JOINT_POSITIONS)
    for leg in range(4):
        fx = C.LEG_FORE_SIGN[leg] * 0.1934 + x_off
        fy = C.LEG_SIDE_SIGN[leg] * 0.142
        np.testing.assert_allclose(p[leg], [fx, fy, z], atol=1e-12)
    # Standing height claimed by constants: base at 0.333 m puts the sphere bottoms at 0.
    assert abs(-z + C.FOOT_RADIUS - 0.33331) < 1e-5
    np.testing.assert_allclose(go2.foot_positions_base(C.DEFAULT_JOINT_POSITIONS), p, atol=1e-12)


def test_analytic_fk_matches_chained_transforms():
    rng = np.random.default_rng(0)
    qs = random_joint_configs(rng, 50)
    p = lk.foot_positions_base(qs)
    for k in range(len(qs)):
        for leg in range(4):
            expected = hand_foot_position(leg, qs[k, 3 * leg : 3 * leg + 3])
            np.testing.assert_allclose(p[k, leg], expected, atol=1e-14)


def test_batched_shapes_and_combined_call():
    rng = np.random.default_rng(1)
    qs = random_joint_configs(rng, 6).reshape(2, 3, 12)
    p = lk.foot_positions_base(qs)
    J = lk.foot_jacobians_base(qs)
    assert p.shape == (2, 3, 4, 3) and J.shape == (2, 3, 4, 3, 3)
    p2, J2 = lk.foot_positions_and_jacobians_base(qs)
    np.testing.assert_allclose(p2, p, atol=1e-15)
    np.testing.assert_allclose(J2, J, atol=1e-15)
    np.testing.assert_allclose(p[1, 2], lk.foot_positions_base(qs[1, 2]), atol=1e-15)
    with pytest.raises(ValueError):
        lk.foot_positions_base(np.zeros(11))
    with pytest.raises(ValueError):
        lk.leg_forward_kinematics(4, np.zeros(3))


# ----------------------------------------------------------------- Jacobians
def central_difference(fun, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """d fun / d x by central differences; fun(x) -> (m,), returns (m, n)."""
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h
        cols.append((fun(x + e) - fun(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_analytic_jacobian_vs_finite_differences():
    rng = np.random.default_rng(2)
    for q in random_joint_configs(rng, 30):
        J = lk.foot_jacobians_base(q)
        J_fd = central_difference(lambda x: lk.foot_positions_base(x).reshape(-1), q).reshape(4, 3, 12)
        for leg in range(4):
            cols = slice(3 * leg, 3 * leg + 3)
            np.testing.assert_allclose(J[leg], J_fd[leg, :, cols], atol=1e-6, rtol=0)
            # A foot does not depend on the other legs' joints.
            others = np.delete(J_fd[leg], np.s_[3 * leg : 3 * leg + 3], axis=1)
            assert np.abs(others).max() < 1e-12
        for leg in range(4):
            np.testing.assert_allclose(lk.leg_jacobian(leg, q[3 * leg : 3 * leg + 3]), J[leg], atol=1e-15)


def test_pinocchio_leg_jacobian_vs_finite_differences(go2):
    rng = np.random.default_rng(3)
    for q in random_joint_configs(rng, 10):
        J = go2.foot_jacobians_base(q)
        J_fd = central_difference(lambda x: go2.foot_positions_base(x).reshape(-1), q).reshape(4, 3, 12)
        for leg in range(4):
            np.testing.assert_allclose(J[leg], J_fd[leg, :, 3 * leg : 3 * leg + 3], atol=1e-6, rtol=0)
        np.testing.assert_allclose(J, lk.foot_jacobians_base(q), atol=1e-12)


def test_pinocchio_world_jacobian_vs_finite_differences(go2):
    """Full 3x18 Jacobian incl. base columns: FD along pin.integrate of nu = [v_b, w_b, dq]."""
    rng = np.random.default_rng(4)
    perm = np.concatenate([np.arange(6), go2.v_index])  # motor-order column -> pinocchio v index
    for _ in range(5):
        pos, quat, q = rng.normal(size=3), random_quat_wxyz(rng), random_joint_configs(rng, 1)[0]
        q_pin = go2.configuration(pos, quat, q)
        J = go2.foot_jacobians_world(pos, quat, q)
        assert J.shape == (4, 3, 18)

        def feet(nu):
            v = np.zeros(18)
            v[perm] = nu
            qp = pin.integrate(go2.model, q_pin, v)
            pos_i = qp[:3]
            quat_i = quat_xyzw_to_wxyz(qp[3:7])
            q_i = qp[go2.q_index]
            return go2.foot_positions_world(pos_i, quat_i, q_i).reshape(-1)

        J_fd = central_difference(feet, np.zeros(18)).reshape(4, 3, 18)
        np.testing.assert_allclose(J, J_fd, atol=1e-6, rtol=0)
        # Joint columns are R @ J_leg (base-frame leg Jacobian) in the leg's own block.
        R = quat_wxyz_to_rotation_matrix(quat)
        J_leg = lk.foot_jacobians_base(q)
        for leg in range(4):
            np.testing.assert_allclose(J[leg][:, 6 + 3 * leg : 9 + 3 * leg], R @ J_leg[leg], atol=1e-12)
        # Base linear-velocity columns: a base-frame velocity moves every foot by R v.
        for leg in range(4):
            np.testing.assert_allclose(J[leg][:, :3], R, atol=1e-12)


def test_foot_velocities_vs_finite_differences():
    rng = np.random.default_rng(5)
    for q in random_joint_configs(rng, 10):
        dq = rng.normal(size=12)
        h = 1e-6
        v_fd = (lk.foot_positions_base(q + h * dq) - lk.foot_positions_base(q - h * dq)) / (2 * h)
        np.testing.assert_allclose(lk.foot_velocities_base(q, dq), v_fd, atol=1e-6, rtol=0)


def test_velocity_ik_inverts_jacobian_and_is_damped_near_singularity():
    rng = np.random.default_rng(6)
    q = C.DEFAULT_JOINT_POSITIONS
    v = rng.normal(size=(4, 3))
    dq = lk.joint_velocities_from_foot_velocities(q, v)
    np.testing.assert_allclose(lk.foot_velocities_base(q, dq), v, atol=1e-12)
    # Stretched knee (calf 0): the Jacobian is singular; the result stays finite and
    # the achievable components are still tracked.
    q_sing = np.tile([0.0, 0.3, 0.0], 4)
    assert np.linalg.svd(lk.foot_jacobians_base(q_sing), compute_uv=False)[:, -1].max() < 1e-12
    dq_sing = lk.joint_velocities_from_foot_velocities(q_sing, v)
    assert np.all(np.isfinite(dq_sing)) and np.abs(dq_sing).max() < 1e3
    v_sing = lk.foot_velocities_base(q_sing, dq_sing)
    J = lk.foot_jacobians_base(q_sing)
    for leg in range(4):
        u, s, _ = np.linalg.svd(J[leg])
        # Components along well-conditioned directions are reproduced.
        np.testing.assert_allclose(u[:, :2].T @ v_sing[leg], u[:, :2].T @ v[leg], rtol=1e-2, atol=1e-3)


# ----------------------------------------------------------------------- IK
def _on_chosen_branch(q: np.ndarray, margin: float = 1e-3) -> np.ndarray:
    """(n, 4) mask: foot below the thigh axis (b > 0) and knee bent backwards."""
    q = q.reshape(-1, 4, 3)
    b = L2 * np.cos(q[..., 1]) + L3 * np.cos(q[..., 1] + q[..., 2])
    return (b > margin) & (q[..., 2] < -margin)


def _angle_diff(a, b):
    return (a - b + np.pi) % (2 * np.pi) - np.pi


def test_ik_round_trip_random_within_limits():
    rng = np.random.default_rng(7)
    qs = random_joint_configs(rng, 20000)
    p = lk.foot_positions_base(qs)
    q_ik = lk.inverse_kinematics(p)
    # Every reachable target is reached.
    np.testing.assert_allclose(lk.foot_positions_base(q_ik), p, atol=1e-9, rtol=0)
    # On the chosen branch the joint angles themselves are recovered.
    mask = _on_chosen_branch(qs)
    assert mask.mean() > 0.3
    err = np.abs(_angle_diff(q_ik.reshape(-1, 4, 3), qs.reshape(-1, 4, 3)))[mask]
    assert err.max() < 1e-8
    # Calf always negative (knee backward).
    assert np.all(q_ik.reshape(-1, 4, 3)[..., 2] <= 0)


def test_ik_round_trip_grid_single_leg():
    for leg in range(4):
        lo, hi = C.JOINT_LOWER_LIMITS[3 * leg : 3 * leg + 3], C.JOINT_UPPER_LIMITS[3 * leg : 3 * leg + 3]
        grid = np.stack(np.meshgrid(*[np.linspace(lo[j], hi[j], 9) for j in range(3)], indexing="ij"), -1)
        for q_leg in grid.reshape(-1, 3):
            p = lk.leg_forward_kinematics(leg, q_leg)
            q_ik = lk.leg_inverse_kinematics(leg, p)
            np.testing.assert_allclose(lk.leg_forward_kinematics(leg, q_ik), p, atol=1e-9, rtol=0)
            b = L2 * math.cos(q_leg[1]) + L3 * math.cos(q_leg[1] + q_leg[2])
            if b > 1e-3:
                assert np.abs(_angle_diff(q_ik, q_leg)).max() < 1e-8


def test_ik_default_pose_and_fully_stretched():
    q = C.DEFAULT_JOINT_POSITIONS
    np.testing.assert_allclose(lk.inverse_kinematics(lk.foot_positions_base(q)), q, atol=1e-12)
    # q = 0 lies exactly on the workspace boundary (leg straight): accepted.
    np.testing.assert_allclose(lk.inverse_kinematics(lk.foot_positions_base(np.zeros(12))), 0.0, atol=1e-6)


def test_ik_unreachable_raises():
    p = lk.foot_positions_base(C.DEFAULT_JOINT_POSITIONS)
    too_far = p.copy()
    too_far[2, 2] = -0.6  # RR 0.6 m below the hip: beyond 0.426 m reach
    with pytest.raises(lk.UnreachableFootError) as err:
        lk.inverse_kinematics(too_far)
    assert isinstance(err.value, ValueError)
    assert err.value.legs == (2,)
    inside_cylinder = p.copy()
    inside_cylinder[1] = C.HIP_POSITIONS_BASE[1] + [0.0, 0.03, -0.03]  # 0.042 m < 0.0955 m from hip axis
    with pytest.raises(lk.UnreachableFootError):
        lk.leg_inverse_kinematics(1, inside_cylinder[1])
    with pytest.raises(lk.UnreachableFootError):
        lk.inverse_kinematics(np.full((4, 3), np.nan))


def test_ik_clamp_projects_onto_workspace():
    rng = np.random.default_rng(8)
    # Dense sample of the full workspace of leg 0 (no joint limits): closest-point reference.
    n = 400_000
    q_all = np.stack(
        [rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(-np.pi, 0, n)], -1
    )
    q_full = np.zeros((n, 12))
    q_full[:, 0:3] = q_all
    cloud = lk.foot_positions_base(q_full)[:, 0]
    hip = C.HIP_POSITIONS_BASE[0]
    targets = hip + np.array(
        [
            [0.0, 0.0, -0.7],  # too far below
            [0.5, -0.2, -0.4],  # too far, forward
            [0.0, -0.02, -0.03],  # inside the hip-axis cylinder
            [0.45, -0.01, 0.0],  # near the axis and too far (corner)
            [0.0, 0.0, 0.0],  # on the hip axis
        ]
    )
    for t in targets:
        with pytest.raises(lk.UnreachableFootError):
            lk.leg_inverse_kinematics(0, t)
        q_leg = lk.leg_inverse_kinematics(0, t, clamp=True)
        p = lk.leg_forward_kinematics(0, q_leg)
        d_clamp = np.linalg.norm(p - t)
        d_cloud = np.linalg.norm(cloud - t, axis=1).min()
        assert d_clamp <= d_cloud + 1e-9, (t, d_clamp, d_cloud)
        assert d_clamp > 0
    # Reachable targets are unchanged by clamp.
    q = random_joint_configs(rng, 100)
    p = lk.foot_positions_base(q)
    np.testing.assert_allclose(lk.foot_positions_base(lk.inverse_kinematics(p, clamp=True)), p, atol=1e-9)


def test_within_joint_limits():
    assert lk.within_joint_limits(C.DEFAULT_JOINT_POSITIONS)
    q = C.DEFAULT_JOINT_POSITIONS.copy()
    q[5] = 0.0  # FL calf 0 > -0.83776
    assert not lk.within_joint_limits(q)


# ------------------------------------------------------- pinocchio vs MuJoCo
def test_pinocchio_matches_mujoco_foot_positions(go2, mj_model):
    data = mujoco.MjData(mj_model)
    foot_geoms = [mj_model.geom(name).id for name in C.FOOT_NAMES]
    for name in C.FOOT_NAMES:
        assert mj_model.geom_size[mj_model.geom(name).id][0] == pytest.approx(C.FOOT_RADIUS)
    rng = np.random.default_rng(9)
    for _ in range(200):
        pos, quat = rng.uniform(-2, 2, size=3), random_quat_wxyz(rng)
        q = random_joint_configs(rng, 1)[0]
        data.qpos[:] = mujoco_qpos(mj_model, pos, quat, q)
        mujoco.mj_kinematics(mj_model, data)
        mj_feet = data.geom_xpos[foot_geoms]
        np.testing.assert_allclose(go2.foot_positions_world(pos, quat, q), mj_feet, atol=1e-6)
        # The analytic FK, placed with the same base pose, agrees too.
        R = data.xmat[mj_model.body("base").id].reshape(3, 3)
        np.testing.assert_allclose(pos + lk.foot_positions_base(q) @ R.T, mj_feet, atol=1e-6)


def test_calf_angular_velocities_match_mujoco(mj_model):
    """omega_calf relative to the base (base frame) = MuJoCo's calf body angular velocity
    with the base at rest; and the rolling-foot formula omega x (r z) by hand."""
    data = mujoco.MjData(mj_model)
    rng = np.random.default_rng(21)
    calf_ids = [mj_model.body(f"{leg}_calf").id for leg in C.LEG_NAMES]
    for _ in range(50):
        q = random_joint_configs(rng, 1)[0]
        dq = rng.normal(0.0, 3.0, 12)
        data.qpos[:] = mujoco_qpos(mj_model, np.zeros(3), np.array([1.0, 0, 0, 0]), q)
        data.qvel[:] = 0.0
        for i, name in enumerate(C.JOINT_NAMES):
            data.qvel[mj_model.joint(name).dofadr[0]] = dq[i]
        mujoco.mj_forward(mj_model, data)
        expected = np.zeros((4, 3))
        for leg, body in enumerate(calf_ids):
            res = np.zeros(6)
            mujoco.mj_objectVelocity(mj_model, data, mujoco.mjtObj.mjOBJ_BODY, body, res, 0)
            expected[leg] = res[:3]  # world-aligned = base-aligned (base at identity)
        np.testing.assert_allclose(lk.calf_angular_velocities_base(q, dq), expected, atol=1e-9)
        # The batched path (and its single-configuration fast path) agree.
        batched = lk.calf_angular_velocities_base(np.stack([q, q]), np.stack([dq, dq]))
        np.testing.assert_allclose(batched, np.stack([expected, expected]), atol=1e-9)
    # By hand: hip at 0, thigh + calf pitching at 2 rad/s -> omega = (0, 2, 0); hip at
    # pi/2 turns the pitch axis onto base z.
    q = np.tile([0.0, 0.8, -1.5], 4)
    dq = np.tile([0.5, 3.0, -1.0], 4)
    np.testing.assert_allclose(lk.calf_angular_velocities_base(q, dq), np.tile([0.5, 2.0, 0.0], (4, 1)), atol=1e-15)
    q[0] = math.pi / 2
    np.testing.assert_allclose(lk.calf_angular_velocities_base(q, dq)[0], [0.5, 0.0, 2.0], atol=1e-15)


def test_quaternion_convention_at_boundary(go2):
    # 90 deg yaw, w-x-y-z: the FR foot (x=+0.1934, y=-0.142) maps to (+0.142, +0.1934).
    yaw90 = np.array([math.cos(math.pi / 4), 0.0, 0.0, math.sin(math.pi / 4)])
    p = go2.foot_positions_world(np.zeros(3), yaw90, np.zeros(12))
    np.testing.assert_allclose(p[0], [0.142, 0.1934, -0.426], atol=1e-12)
    q_pin = go2.configuration(np.zeros(3), yaw90, np.zeros(12))
    np.testing.assert_allclose(q_pin[3:7], quat_wxyz_to_xyzw(yaw90), atol=1e-15)  # pinocchio x-y-z-w
    np.testing.assert_allclose(quat_xyzw_to_wxyz(quat_wxyz_to_xyzw(yaw90)), yaw90)
    # Non-unit quaternions are normalised; invalid ones rejected.
    np.testing.assert_allclose(go2.foot_positions_world(np.zeros(3), 3 * yaw90, np.zeros(12)), p, atol=1e-12)
    with pytest.raises(ValueError):
        go2.foot_positions_world(np.zeros(3), np.zeros(4), np.zeros(12))
    with pytest.raises(ValueError):
        go2.foot_positions_world(np.zeros(3), np.array([np.nan, 0, 0, 1.0]), np.zeros(12))


def test_joint_mapping_is_by_name(tmp_path, go2):
    """Reorder the legs in the MJCF: same motor-order q must give the same feet."""
    tree = ET.parse(default_model_path())
    base = tree.getroot().find("./worldbody/body[@name='base']")
    legs = [b for b in base.findall("body")]
    for b in legs:
        base.remove(b)
    for b in reversed(legs):  # RL, RR, FL, FR
        base.append(b)
    for key in tree.getroot().iter("key"):  # the keyframe assumes the original order
        key.attrib.pop("qpos", None)
    path = tmp_path / "go2_reordered.xml"
    tree.write(path)
    shuffled = Go2Model(path)
    assert not np.array_equal(shuffled.q_index, go2.q_index)
    rng = np.random.default_rng(10)
    for _ in range(5):
        pos, quat, q = rng.normal(size=3), random_quat_wxyz(rng), random_joint_configs(rng, 1)[0]
        f = rng.normal(size=(4, 3))
        for method, args in [
            ("foot_positions_world", (pos, quat, q)),
            ("foot_jacobians_world", (pos, quat, q)),
            ("feedforward_torques", (q, f, quat)),
        ]:
            expected = getattr(go2, method)(*args)
            np.testing.assert_allclose(getattr(shuffled, method)(*args), expected, atol=1e-12)


# --------------------------------------------------------- mass properties
def test_total_mass_equals_xml_body_masses(go2, mj_model):
    root = ET.parse(default_model_path()).getroot()
    masses = [float(inertial.get("mass")) for inertial in root.iter("inertial")]
    # Every body carries an explicit <inertial mass=...> (no inertia from geoms).
    assert len(masses) == len(list(root.iter("body"))) == 13
    assert go2.total_mass == pytest.approx(sum(masses), abs=1e-12)
    assert go2.total_mass == pytest.approx(mj_model.body_mass.sum(), abs=1e-9)
    assert 15.0 <= go2.total_mass <= 15.3  # docs/architecture.md (Conventions): ~15.0-15.2 kg


def test_com_and_composite_inertia_match_mujoco(go2, mj_model):
    data = mujoco.MjData(mj_model)
    rng = np.random.default_rng(11)
    for q in [C.DEFAULT_JOINT_POSITIONS, *random_joint_configs(rng, 3)]:
        data.qpos[:] = mujoco_qpos(mj_model, np.zeros(3), [1, 0, 0, 0], q)
        mujoco.mj_kinematics(mj_model, data)
        mujoco.mj_comPos(mj_model, data)
        com = data.subtree_com[mj_model.body("base").id]
        inertia = np.zeros((3, 3))
        for b in range(1, mj_model.nbody):  # body frames = base frame (identity base pose)
            R = data.ximat[b].reshape(3, 3)
            r = data.xipos[b] - com
            m = mj_model.body_mass[b]
            inertia += R @ np.diag(mj_model.body_inertia[b]) @ R.T + m * (r @ r * np.eye(3) - np.outer(r, r))
        com_pin, inertia_pin = go2.composite_inertia(q)
        np.testing.assert_allclose(com_pin, com, atol=1e-9)
        np.testing.assert_allclose(go2.com_base(q), com, atol=1e-9)
        np.testing.assert_allclose(inertia_pin, inertia, atol=1e-9)
    np.testing.assert_allclose(go2.default_inertia_base, go2.composite_inertia()[1], atol=1e-15)
    assert np.all(np.linalg.eigvalsh(go2.default_inertia_base) > 0)
    np.testing.assert_allclose(go2.default_inertia_base, go2.default_inertia_base.T, atol=1e-15)
    assert go2.base_body_inertia.mass == pytest.approx(6.921)


# -------------------------------------------------------- feed-forward torque
def test_feedforward_torques_default_pose_by_hand(go2):
    """Standing, level base, vertical GRF m g / 4 per foot: planar 2-link statics."""
    F = go2.total_mass * C.GRAVITY / 4  # 37.29 N
    grf = np.tile([0.0, 0.0, F], (4, 1))
    tau = go2.feedforward_torques(C.DEFAULT_JOINT_POSITIONS, grf, [1, 0, 0, 0])
    # Torque the ground force exerts about each joint axis (y for thigh/calf):
    # tau_y = (r x f)_y = r_z f_x - r_x f_z = -r_x F, r = foot - joint; the motor
    # torque is its opposite: tau_ff = +r_x F.
    r_x_calf = -0.213 * math.sin(0.8 - 1.5)  # foot ahead of the knee: +0.1372 m
    r_x_thigh = -0.213 * (math.sin(0.8) + math.sin(0.8 - 1.5))  # -0.01557 m
    calf = r_x_calf * F  # +5.117 N m
    thigh = r_x_thigh * F  # -0.580 N m
    # Hip (x axis): tau_x = r_y f_z = r_y F with r_y = side * 0.0955; motor: -r_y F.
    for leg in range(4):
        hip = -C.LEG_SIDE_SIGN[leg] * 0.0955 * F  # +3.561 N m right legs, -3.561 left
        np.testing.assert_allclose(tau[3 * leg : 3 * leg + 3], [hip, thigh, calf], atol=1e-9)
    assert calf == pytest.approx(5.117, abs=1e-3)
    # Same through the one-pass API.
    kin = go2.foot_kinematics(np.array([0.0, 0.0, 0.333]), [1, 0, 0, 0], C.DEFAULT_JOINT_POSITIONS)
    np.testing.assert_allclose(kin.feedforward_torques(grf), tau, atol=1e-12)


def test_feedforward_torques_moments_about_joint_axes(go2):
    """Random pose and forces: tau_j = -((p_foot - p_joint) x f) . axis_j, world frame."""
    rng = np.random.default_rng(12)
    for _ in range(10):
        pos, quat, q = rng.normal(size=3), random_quat_wxyz(rng), random_joint_configs(rng, 1)[0]
        f = rng.normal(size=(4, 3)) * 50
        f[1] = 0.0  # FL swing: zero force -> zero torque
        tau = go2.feedforward_torques(q, f, quat)
        np.testing.assert_array_equal(tau[3:6], 0.0)
        go2.foot_positions_world(pos, quat, q)  # kinematics at this pose in go2.data
        feet = go2.foot_positions_world(pos, quat, q)
        for i, name in enumerate(C.JOINT_NAMES):
            leg = i // 3
            jid = go2.model.getJointId(name)
            M = go2.data.oMi[jid]
            axis_local = [1.0, 0, 0] if name.endswith("hip_joint") else [0, 1.0, 0]
            axis = M.rotation @ axis_local
            expected = -np.cross(feet[leg] - M.translation, f[leg]) @ axis
            assert tau[i] == pytest.approx(expected, abs=1e-9)
        kin = go2.foot_kinematics(pos, quat, q)
        np.testing.assert_allclose(kin.feedforward_torques(f), tau, atol=1e-12)


def test_feedforward_torques_match_mujoco_applyft(go2, mj_model):
    """-J^T f from MuJoCo's own Jacobian at the foot geom (mj_applyFT)."""
    data = mujoco.MjData(mj_model)
    rng = np.random.default_rng(13)
    dof = [mj_model.joint(name).dofadr[0] for name in C.JOINT_NAMES]
    for _ in range(10):
        pos, quat, q = rng.normal(size=3), random_quat_wxyz(rng), random_joint_configs(rng, 1)[0]
        f = rng.normal(size=(4, 3)) * 50
        data.qpos[:] = mujoco_qpos(mj_model, pos, quat, q)
        mujoco.mj_kinematics(mj_model, data)
        mujoco.mj_comPos(mj_model, data)
        qfrc = np.zeros(mj_model.nv)
        for leg, foot in enumerate(C.FOOT_NAMES):
            g = mj_model.geom(foot)
            mujoco.mj_applyFT(mj_model, data, f[leg], np.zeros(3), data.geom_xpos[g.id], g.bodyid[0], qfrc)
        np.testing.assert_allclose(go2.feedforward_torques(q, f, quat), -qfrc[dof], atol=1e-9)


def _fixed_base_spec(height: float | None = None, floor: bool = False) -> mujoco.MjSpec:
    spec = mujoco.MjSpec.from_file(str(default_model_path()))
    base = spec.body("base")
    spec.delete(base.first_joint())  # weld the base to the world
    for key in list(spec.keys):
        spec.delete(key)
    if height is not None:
        base.pos = [0.0, 0.0, height]
    if floor:
        spec.worldbody.add_geom(
            name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[5, 5, 0.1], contype=0, conaffinity=1
        )
    return spec


def test_feedforward_torques_static_equilibrium_in_mujoco(go2):
    """Fixed base, no gravity/constraints: foot forces f + tau_ff give zero joint acceleration."""
    m = _fixed_base_spec().compile()
    m.opt.gravity[:] = 0.0
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONSTRAINT | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    d = mujoco.MjData(m)
    dof = [m.joint(name).dofadr[0] for name in C.JOINT_NAMES]
    rng = np.random.default_rng(14)
    for _ in range(5):
        q = random_joint_configs(rng, 1)[0]
        f = rng.normal(size=(4, 3)) * 50
        for i, name in enumerate(C.JOINT_NAMES):
            d.qpos[m.joint(name).qposadr[0]] = q[i]
        d.qvel[:] = 0.0
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        qfrc = np.zeros(m.nv)
        for leg, foot in enumerate(C.FOOT_NAMES):
            g = m.geom(foot)
            mujoco.mj_applyFT(m, d, f[leg], np.zeros(3), d.geom_xpos[g.id], g.bodyid[0], qfrc)
        body_quat = d.xquat[m.body("base").id].copy()
        qfrc[dof] += go2.feedforward_torques(q, f, body_quat)
        d.qfrc_applied[:] = qfrc
        mujoco.mj_forward(m, d)
        assert np.abs(qfrc).max() < 1e-9
        assert np.abs(d.qacc).max() < 1e-6


def test_feedforward_torques_produce_contact_forces_in_mujoco(go2):
    """Base welded at standing height on a floor; tau_ff(m g / 4) + leg gravity
    compensation: the measured contact force on each foot settles to m g / 4."""
    F = go2.total_mass * C.GRAVITY / 4
    p_feet = lk.foot_positions_base(C.DEFAULT_JOINT_POSITIONS)
    height = -p_feet[0, 2] + C.FOOT_RADIUS - 0.001  # feet 1 mm into the floor
    m = _fixed_base_spec(height=height, floor=True).compile()
    d = mujoco.MjData(m)
    for i, name in enumerate(C.JOINT_NAMES):
        d.qpos[m.joint(name).qposadr[0]] = C.DEFAULT_JOINT_POSITIONS[i]
    qadr = [m.joint(name).qposadr[0] for name in C.JOINT_NAMES]
    dof = [m.joint(name).dofadr[0] for name in C.JOINT_NAMES]
    grf = np.tile([0.0, 0.0, F], (4, 1))
    mujoco.mj_forward(m, d)
    for _ in range(1500):  # 3 s at 2 ms
        q = d.qpos[qadr]
        d.qfrc_applied[dof] = go2.feedforward_torques(q, grf, [1, 0, 0, 0]) + d.qfrc_bias[dof]
        mujoco.mj_step(m, d)
    mujoco.mj_forward(m, d)
    assert np.abs(d.qvel).max() < 1e-4
    floor = m.geom("floor").id
    foot_ids = {m.geom(name).id: leg for leg, name in enumerate(C.FOOT_NAMES)}
    measured = np.zeros((4, 3))
    for c_id in range(d.ncon):
        con = d.contact[c_id]
        assert floor in (con.geom1, con.geom2)
        other = con.geom2 if con.geom1 == floor else con.geom1
        assert other in foot_ids, f"unexpected contact with {m.geom(other).name}"
        wrench = np.zeros(6)
        mujoco.mj_contactForce(m, d, c_id, wrench)
        f_world = con.frame.reshape(3, 3).T @ wrench[:3]  # force on geom2, world
        measured[foot_ids[other]] += f_world if con.geom2 == other else -f_world
    np.testing.assert_allclose(measured, grf, atol=1e-4)  # N (measured: ~1e-9 N)
    # The touch sensors (what LowState reports) agree.
    touch = np.array([d.sensor(f"{leg}_foot_touch").data[0] for leg in C.LEG_NAMES])
    np.testing.assert_allclose(touch, F, atol=1e-4)


# -------------------------------------------------------------- misc / API
def test_model_loads_from_packaged_path(go2):
    assert go2.mjcf_path == default_model_path() and go2.mjcf_path.is_file()
    assert go2.model.nq == 19 and go2.model.nv == 18
    for i, name in enumerate(C.JOINT_NAMES):
        joint = go2.model.joints[go2.model.getJointId(name)]
        assert go2.q_index[i] == joint.idx_q and go2.v_index[i] == joint.idx_v
    with pytest.raises(FileNotFoundError):
        Go2Model("/nonexistent/go2.xml")


def test_cache_does_not_return_stale_results(go2):
    rng = np.random.default_rng(15)
    q1, q2 = random_joint_configs(rng, 2)
    quat = random_quat_wxyz(rng)
    p1 = go2.foot_positions_world(np.zeros(3), quat, q1)
    q_mut = q1.copy()
    go2.foot_positions_world(np.zeros(3), quat, q_mut)
    q_mut[:] = q2  # mutate the caller's array in place
    expected = lk.foot_positions_base(q2) @ quat_wxyz_to_rotation_matrix(quat).T
    np.testing.assert_allclose(go2.foot_positions_world(np.zeros(3), quat, q_mut), expected, atol=1e-12)
    go2.composite_inertia(q2)  # overwrites pinocchio data
    np.testing.assert_allclose(go2.foot_positions_world(np.zeros(3), quat, q1), p1, atol=1e-12)
