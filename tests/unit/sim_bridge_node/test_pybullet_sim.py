"""PyBulletGo2Simulator: the PyBullet back-end of the bridge, by the same standards as MuJoCo's.

Expected numbers are worked out without PyBullet: statics of the standing robot (the
weight on the feet, split front/rear by the moment balance about the centre of mass,
which pinocchio computes from the URDF), the motor law by hand, the terminal velocity of
a joint under a constant torque against the MJCF's damping and friction, impulse and
momentum, the generated terrain's heights, and MuJoCo's own spawn pose.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pb = pytest.importorskip("pybullet", reason="the PyBullet engine needs pybullet (requirements/base.lock)")

from go2_common import constants as C  # noqa: E402
from go2_common.rotations import quaternion_to_rotation_matrix  # noqa: E402
from go2_common.scene import SceneConfig, TerrainConfig, generate_heightfield, standing_base_height  # noqa: E402
from go2_common.types import MOTOR_MODE_OFF, MotorCommand  # noqa: E402
from sim_bridge_node.backend import SimulatorConfig, create_simulator  # noqa: E402
from sim_bridge_node.pybullet_sim import PHYSICS_DT, PyBulletGo2Simulator  # noqa: E402
from sim_bridge_node.simulator import Go2Simulator  # noqa: E402

from sim_test_helpers import run, scripted_trajectory, stand_command, stand_heights  # noqa: E402

TICKS_PER_S = int(round(1.0 / C.CONTROL_DT))
G = C.GRAVITY


def config(**changes) -> SimulatorConfig:
    """A SimulatorConfig at PyBullet's physics step; ``terrain=`` and other fields as given."""
    terrain = changes.pop("terrain", TerrainConfig())
    return SimulatorConfig(scene=SceneConfig(physics_dt=PHYSICS_DT, terrain=terrain), **changes)


def zero_gravity(sim: PyBulletGo2Simulator) -> None:
    pb.setGravity(0.0, 0.0, 0.0, physicsClientId=sim._client)  # until the next reset rebuilds the world


def linear_momentum(sim: PyBulletGo2Simulator) -> np.ndarray:
    """Sum of m v over every link, world (3,), kg m/s: from PyBullet's link CoM velocities."""
    c, robot = sim._client, sim._robot
    total = pb.getDynamicsInfo(robot, -1, physicsClientId=c)[0] * np.array(pb.getBaseVelocity(robot, physicsClientId=c)[0])
    for link in range(pb.getNumJoints(robot, physicsClientId=c)):
        state = pb.getLinkState(robot, link, computeLinkVelocity=1, physicsClientId=c)
        total = total + pb.getDynamicsInfo(robot, link, physicsClientId=c)[0] * np.array(state[6])
    return total


@pytest.fixture(scope="module")
def standing_run():
    """Stand 2 s to settle with hand gravity compensation, then 4 s; heights and the simulator."""
    sim = PyBulletGo2Simulator()
    yield sim, stand_heights(sim, 2.0, 4.0)
    sim.close()


def test_stands_at_the_kinematic_height_and_the_imu_reads_rest(standing_run):
    sim, heights = standing_run
    assert np.ptp(heights) < 0.005
    assert abs(heights.mean() - standing_base_height()) < 0.01
    state = sim.read_state()
    assert np.linalg.norm(state.accelerometer) == pytest.approx(G, abs=0.01)
    assert state.accelerometer[2] == pytest.approx(G, abs=0.05)
    assert np.all(np.abs(state.gyroscope) < 1e-3)
    _, quat, _, _ = sim.ground_truth()
    np.testing.assert_allclose(state.quaternion, quat, atol=1e-12)  # the IMU is aligned with the base
    assert sim.divergences == 0 and sim.rejected_commands == 0 and sim.ground_penetration_m() < 0.002


def test_the_feet_carry_the_weight_split_by_the_moment_balance(standing_run):
    """Sum of the foot forces = m g; front pair / rear pair from the moments about the CoM:
    F_front = m g (x_com - x_rear) / (x_front - x_rear), with the CoM and feet of the
    measured pose from pinocchio on the URDF (no PyBullet in the expectation)."""
    import pinocchio as pin

    from go2_common.urdf import go2_urdf

    sim, _ = standing_run
    state = sim.read_state()
    pos, quat, _, _ = sim.ground_truth()
    model = pin.buildModelFromXML(go2_urdf(), pin.JointModelFreeFlyer())
    data = model.createData()
    q = np.zeros(model.nq)
    q[:3], q[3:7] = pos, [*quat[1:], quat[0]]
    for name, value in zip(C.JOINT_NAMES, state.q):
        q[model.joints[model.getJointId(name)].idx_q] = value
    pin.framesForwardKinematics(model, data, q)
    com_x = pin.centerOfMass(model, data, q)[0]
    feet_x = [data.oMf[model.getFrameId(f)].translation[0] for f in C.FOOT_NAMES]
    front_x, rear_x = np.mean(feet_x[:2]), np.mean(feet_x[2:])
    weight = sim.total_mass * G
    assert state.foot_force.sum() == pytest.approx(weight, rel=0.005)
    assert state.foot_force[:2].sum() == pytest.approx(weight * (com_x - rear_x) / (front_x - rear_x), rel=0.02)
    assert state.foot_force[0] == pytest.approx(state.foot_force[1], rel=0.02)  # left/right symmetric


def test_the_motor_law_by_hand():
    """One tick = two physics steps at 1 ms: tau_est is the law of the second.  Motors with
    kp = kd = 0 output tau exactly; a target 1 rad away at kp 150 saturates at the limit;
    a motor in mode OFF outputs 0; motor strength 0.8 scales it all."""
    for strength in (1.0, 0.8):
        sim = PyBulletGo2Simulator(config(motor_strength=strength))
        sim.reset(initial="standing")
        tau_ff = np.linspace(-3.0, 3.0, 12)
        cmd = MotorCommand(q=C.DEFAULT_JOINT_POSITIONS.copy(), dq=np.zeros(12), kp=np.zeros(12), kd=np.zeros(12),
                           tau=tau_ff.copy())
        far = np.array([1, 2, 4, 5])  # FR thigh/calf, FL thigh/calf: targets 1 rad from the pose
        cmd.q[far] = [1.8, -2.5, 1.8, -2.5]
        cmd.kp[far] = 150.0
        cmd.mode[11] = MOTOR_MODE_OFF
        assert sim.set_motor_command(cmd)[0]
        sim.step_tick()
        expected = tau_ff.copy()
        expected[far] = np.array([1.0, -1.0, 1.0, -1.0]) * C.TORQUE_LIMITS[far]  # 150 N m/rad x 1 rad: clamped
        expected[11] = 0.0
        np.testing.assert_allclose(sim.read_state().tau_est, strength * expected, atol=1e-12)
        sim.close()


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
def test_joint_damping_and_friction_are_the_mjcf_s(engine):
    """Floating in zero gravity, the FR hip driven by a constant torque tau (kp = kd = 0), the
    other joints held: the joint settles at the speed where the torque meets the MJCF's
    damping D = 2 N m s/rad and dry friction 0.2 N m: dq = (tau - 0.2) / D = 0.5 rad/s for
    tau = 1.2, and it does not move for tau = 0.15 < 0.2.  Both engines."""
    sim = create_simulator(engine, config() if engine == "pybullet" else SimulatorConfig())
    speeds = {}
    for tau in (0.15, 1.2):
        sim.reset(initial="dropped", drop_height=1.0)
        if engine == "pybullet":
            zero_gravity(sim)
        else:
            sim.model.opt.gravity[:] = 0.0
        cmd = MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5)
        cmd.kp[0] = cmd.kd[0] = 0.0
        cmd.tau[0] = tau
        sim.set_motor_command(cmd)
        speeds[tau] = run(sim, TICKS_PER_S // 4, lambda s: s.read_state().dq[0])  # 0.25 s
    assert speeds[1.2][-50:] == pytest.approx(0.5, abs=0.002)
    # MuJoCo's friction is a soft constraint: it creeps at a few mrad/s below the threshold.
    assert np.abs(speeds[0.15][-50:]).max() < (1e-3 if engine == "pybullet" else 6e-3)
    sim.close()


def test_damping_mode_lets_the_robot_down_and_it_comes_to_rest():
    """From standing in damping mode (kd 5): the robot folds to the ground in 3 s and lies
    still -- the reason for the 1 ms step, where at 2 ms the folded hips oscillate."""
    sim = PyBulletGo2Simulator()
    sim.reset(initial="standing")
    assert sim.damping_active
    speeds = run(sim, 3 * TICKS_PER_S, lambda s: np.abs(s.read_state().dq).max())
    assert sim.ground_truth()[0][2] < 0.15
    assert speeds.max() < 5.0 and speeds[-TICKS_PER_S // 2:].max() < 0.05
    with pytest.raises(ValueError, match="0.001"):
        PyBulletGo2Simulator(SimulatorConfig())  # 0.002 s: refused, with the reason
    sim.close()


def test_spawn_poses_are_mujoco_s():
    """The lowest point of the robot at the lying pose, PyBullet's closest-point query against
    MuJoCo's geometry of the MJCF: the same spawn height (to the URDF's 1 mm margins)."""
    bullet, mujoco_sim = PyBulletGo2Simulator(config(initial_yaw_rad=0.3)), Go2Simulator(SimulatorConfig(initial_yaw_rad=0.3))
    for initial in ("standing", "lying", "dropped"):
        bullet.reset(initial=initial)
        mujoco_sim.reset(initial=initial)
        for ours, theirs in zip(bullet.ground_truth()[:2], mujoco_sim.ground_truth()[:2]):
            np.testing.assert_allclose(ours, theirs, atol=1e-6)
        np.testing.assert_allclose(bullet.read_state().q, mujoco_sim.read_state().q, atol=1e-12)
    bullet.close()


def test_free_fall_reads_no_specific_force_and_the_gyro_is_in_the_base_frame():
    """Dropped from 1 m, damped legs at rest: the accelerometer reads a - g = 0.  A base yawed
    by 90 deg spinning at 1 rad/s about world x reads -1 rad/s about its own y."""
    sim = PyBulletGo2Simulator(config(initial_yaw_rad=math.pi / 2))
    sim.reset(initial="dropped", drop_height=1.0)
    run(sim, 5)
    np.testing.assert_allclose(sim.read_state().accelerometer, 0.0, atol=1e-6)
    zero_gravity(sim)
    pb.resetBaseVelocity(sim._robot, [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], physicsClientId=sim._client)
    sim._read_physics_state()
    sim.step_tick()
    state = sim.read_state()
    np.testing.assert_allclose(state.gyroscope, [0.0, -1.0, 0.0], atol=0.01)
    np.testing.assert_allclose(sim.ground_truth()[3], state.gyroscope, atol=1e-12)
    sim.close()


def test_a_push_changes_the_momentum_by_its_impulse():
    """50 N for 0.2 s in zero gravity: the robot's momentum (sum of m v over the links) grows
    by F t = 10 N s along the push, in the world frame; a body-frame push on a robot yawed
    by 90 deg acts along world +y.  The base (legs held) moves with the CoM: dv = F t / m.
    Bullet's step in joint coordinates keeps momentum to ~2e-3 kg m/s while the legs swing
    (measured with no push at all): the tolerance, 5e-4 of the impulse."""
    for frame, yaw, direction in (("world", 0.0, [1.0, 0.0, 0.0]), ("body", math.pi / 2, [0.0, 1.0, 0.0])):
        sim = PyBulletGo2Simulator(config(initial_yaw_rad=yaw))
        sim.reset(initial="dropped", drop_height=1.0)
        zero_gravity(sim)
        sim.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5))
        p0 = linear_momentum(sim)
        sim.apply_push([50.0, 0.0, 0.0], duration_s=0.2, frame=frame)
        run(sim, int(round(0.2 / C.CONTROL_DT)))
        assert not sim.push_active
        run(sim, 50)
        np.testing.assert_allclose(linear_momentum(sim) - p0, 10.0 * np.array(direction), atol=5e-3)
        np.testing.assert_allclose(sim.ground_truth()[2], 10.0 / sim.total_mass * np.array(direction), atol=0.02)
        sim.close()


def test_a_payload_adds_its_mass_and_weight_and_goes_again():
    sim = PyBulletGo2Simulator()
    sim.reset(initial="standing")
    sim.set_motor_command(stand_command(sim.total_mass))
    mean_force = lambda ticks: run(sim, ticks, lambda s: s.read_state().foot_force.sum())[-ticks // 4:].mean()  # noqa: E731
    before, mass0 = mean_force(TICKS_PER_S), sim.total_mass
    height = sim.ground_truth()[0][2]
    sim.set_payload(3.0, (0.02, 0.0, 0.06))
    assert sim.total_mass == pytest.approx(mass0 + 3.0, abs=1e-12)
    assert sim.ground_truth()[0][2] == pytest.approx(height, abs=1e-9)  # the robot stays where it was
    np.testing.assert_allclose(sim.payload_offset_base, [0.02, 0.0, 0.06])
    assert mean_force(TICKS_PER_S) - before == pytest.approx(3.0 * G, rel=0.02)
    sim.remove_payload()
    assert sim.total_mass == pytest.approx(mass0, abs=1e-12)
    assert mean_force(TICKS_PER_S) == pytest.approx(before, rel=0.005)
    with pytest.raises(ValueError):
        sim.set_payload(-1.0)
    sim.close()


def test_friction_decides_whether_the_robot_slides_down_a_slope():
    """Lying on a 15 deg slope: it holds with mu 1 > tan 15 deg = 0.27 and slides with 0.1
    (at least g (sin - mu cos) t^2 / 2 = 0.2 m along the slope in 0.5 s, taken as 0.15)."""
    sim = PyBulletGo2Simulator(config(terrain=TerrainConfig(kind="slope", slope_deg=15.0)))
    drift = {}
    for mu in (1.0, 0.1):
        sim.reset(initial="lying")
        sim.set_friction(mu)
        run(sim, TICKS_PER_S)
        start = sim.ground_truth()[0]
        run(sim, TICKS_PER_S // 2)
        drift[mu] = sim.ground_truth()[0][0] - start[0]
    assert abs(drift[1.0]) < 0.005
    assert drift[0.1] < -0.15
    with pytest.raises(ValueError):
        sim.set_friction(0.0)
    sim.close()


def test_uneven_terrain_has_the_generated_heights_and_the_robot_stands_on_its_patch():
    terrain = TerrainConfig(kind="uneven", uneven_height_range_m=0.06, uneven_seed=3)
    sim = PyBulletGo2Simulator(config(terrain=terrain))
    heights, half = generate_heightfield(terrain)
    spacing = 2.0 * half / (heights.shape[0] - 1)
    rng = np.random.default_rng(2)
    for row, col in rng.integers(0, heights.shape[0], size=(25, 2)):
        x, y = -half + col * spacing, -half + row * spacing
        hit = pb.rayTest([x, y, 1.0], [x, y, -1.0], physicsClientId=sim._client)[0]
        assert hit[3][2] == pytest.approx(heights[row, col], abs=1e-6), (row, col)
    sim.reset(initial="standing")
    sim.set_motor_command(stand_command(sim.total_mass))
    assert abs(run(sim, TICKS_PER_S)[-1] - standing_base_height()) < 0.01
    sim.close()


def test_the_same_commands_give_the_same_trajectory_and_reset_restores_everything():
    sim_a, sim_b = PyBulletGo2Simulator(), PyBulletGo2Simulator()
    a = scripted_trajectory(sim_a, seed=11, payload_tick=150)
    assert np.array_equal(a, scripted_trajectory(sim_b, seed=11, payload_tick=150))
    assert np.array_equal(a, scripted_trajectory(sim_a, seed=11, payload_tick=150))  # reset undoes the payload
    sim_a.close()
    sim_b.close()


def test_divergence_resets_to_damping_instead_of_crashing():
    sim = PyBulletGo2Simulator()
    sim.set_motor_command(stand_command(sim.total_mass))
    run(sim, 10)
    sim.apply_push([1e30, 0.0, 0.0])  # absurd force: absurd velocities
    sim.step_tick()
    assert sim.divergences == 1 and sim.damping_active and not sim.push_active
    pos, _, _, _ = sim.ground_truth()
    assert np.all(np.isfinite(pos)) and pos[2] == pytest.approx(standing_base_height())
    assert sim.tick == 11
    run(sim, 10)
    assert sim.divergences == 1
    sim.close()


def test_the_quaternion_and_ground_truth_follow_the_start_yaw_and_slope():
    """start yaw 90 deg on a 10 deg slope rising towards +x: the tilt about world y puts the
    base's x axis at (cos a, 0, sin a) and z at (-sin a, 0, cos a); the yaw then turns both
    about world z, (x, y) -> (-y, x)."""
    sim = PyBulletGo2Simulator(config(initial_yaw_rad=math.pi / 2, terrain=TerrainConfig(kind="slope")))
    sim.reset(initial="standing")
    rot = quaternion_to_rotation_matrix(sim.read_state().quaternion)
    a = math.radians(10.0)
    np.testing.assert_allclose(rot[:, 0], [0.0, math.cos(a), math.sin(a)], atol=1e-6)
    np.testing.assert_allclose(rot[:, 2], [0.0, -math.sin(a), math.cos(a)], atol=1e-6)
    np.testing.assert_allclose(sim.ground_truth()[1], sim.read_state().quaternion, atol=1e-12)
    sim.close()
