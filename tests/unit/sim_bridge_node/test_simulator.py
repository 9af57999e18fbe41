"""Go2Simulator: motor law, standing, drop, determinism, push, payload, bad commands, IMU.

Expected numbers are worked out independently of MuJoCo where possible (leg statics
by hand, impulse-momentum, weight of the payload).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from go2_common.rotations import quaternion_to_rpy

from go2_common import constants as C
from go2_common.scene import SceneConfig, TerrainConfig, standing_base_height
from sim_bridge_node.simulator import (
    Go2Simulator,
    MotorCommand,
    NoiseConfig,
    SimulatorConfig,
    validate_motor_command,
)

from sim_test_helpers import gravity_compensation, run, scripted_trajectory, stand_command, stand_heights

TICKS_PER_S = int(round(1.0 / C.CONTROL_DT))
G = C.GRAVITY


@pytest.fixture(scope="module")
def standing_run():
    """Stand 2 s to settle, then 10 s of sim; returns heights and the final state."""
    sim = Go2Simulator()
    return sim, stand_heights(sim, 2.0, 10.0)


def test_gravity_compensation_by_hand_is_close_to_calf_torque_at_rest(standing_run):
    sim, _ = standing_run
    tau_est = sim.read_state().tau_est
    # Calf torques (the largest) within 20% of the hand value: leg mass and the CoM's
    # forward offset redistribute load front/rear.
    hand = gravity_compensation(sim.total_mass)
    np.testing.assert_allclose(tau_est[2::3].mean(), hand[2], rtol=0.2)


def test_pd_stand_holds_base_height_for_10_s(standing_run):
    sim, heights = standing_run
    settled = heights[0]
    assert np.max(np.abs(heights - settled)) < 0.01
    # ... and stands near the kinematic standing height (contact penetration ~1 mm).
    assert abs(np.mean(heights) - standing_base_height()) < 0.01
    assert sim.divergences == 0 and sim.rejected_commands == 0


def test_accelerometer_reads_gravity_reaction_at_rest(standing_run):
    sim, _ = standing_run
    state = sim.read_state()
    assert state.accelerometer[2] == pytest.approx(G, abs=0.05)
    assert np.linalg.norm(state.accelerometer) == pytest.approx(G, abs=0.01)
    assert np.all(np.abs(state.gyroscope) < 1e-3)
    # Orientation reading agrees with ground truth and rpy with the quaternion.
    _, quat, _, _ = sim.ground_truth()
    np.testing.assert_allclose(state.quaternion, quat, atol=1e-12)
    np.testing.assert_allclose(state.rpy, quaternion_to_rpy(quat), atol=1e-12)


def test_foot_forces_carry_the_weight_at_rest(standing_run):
    sim, _ = standing_run
    assert sim.read_state().foot_force.sum() == pytest.approx(sim.total_mass * G, rel=0.01)


def test_payload_adds_its_weight_to_the_foot_forces():
    sim = Go2Simulator()
    sim.reset(initial="standing")
    sim.set_motor_command(stand_command(sim.total_mass))
    mean_force = lambda ticks: run(sim, ticks, lambda s: s.read_state().foot_force.sum())[-ticks // 4 :].mean()
    before = mean_force(TICKS_PER_S)
    mass0 = sim.total_mass
    payload = 3.0
    sim.set_payload(payload, (0.02, 0.0, 0.06))
    assert sim.total_mass == pytest.approx(mass0 + payload, abs=1e-12)
    after = mean_force(TICKS_PER_S)
    assert after - before == pytest.approx(payload * G, rel=0.02)
    sim.remove_payload()
    assert sim.total_mass == pytest.approx(mass0, abs=1e-12)
    assert mean_force(TICKS_PER_S) == pytest.approx(before, rel=0.005)


def test_drop_from_0_4_m_with_zero_command_comes_to_rest_without_sinking():
    sim = Go2Simulator()
    sim.reset(initial="dropped", drop_height=0.4)
    assert sim.ground_truth()[0][2] == pytest.approx(0.4)
    assert sim.data.ncon == 0  # starts in the air
    assert sim.set_motor_command(MotorCommand())[0]  # kp = kd = tau = 0
    deepest = max(run(sim, 3 * TICKS_PER_S, lambda s: s.ground_penetration_m()))
    _, _, lin_vel, ang_vel = sim.ground_truth()
    assert np.linalg.norm(lin_vel) < 0.01 and np.linalg.norm(ang_vel) < 0.05
    # At rest, every robot-ground contact penetrates less than 3 mm (soft contacts
    # settle at ~1 mm under the robot's weight); the impact transient stays < 2 cm.
    contacts = [sim.data.contact[i] for i in range(sim.data.ncon)]
    assert contacts and all(c.dist > -0.003 for c in contacts)
    assert deepest < 0.02
    assert sim.divergences == 0


def test_push_changes_velocity_by_impulse_over_mass():
    """50 N along x for 0.2 s on the robot floating in zero gravity (no contacts).

    Impulse-momentum: the CoM velocity changes by F t / m (the wrench is constant
    over each physics step and joint forces are internal); the discrete integrator
    keeps momentum only up to O(dt x leg motion) (measured 1.3e-6 relative): 1e-4.
    The base moves with the CoM up to the small swing of the PD-held legs against
    the base, a few % at kp = 50 (measured ~1.4%): tolerance 3%.
    """
    sim = Go2Simulator()
    sim.reset(initial="dropped", drop_height=1.0)
    sim.model.opt.gravity[:] = 0.0
    sim.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5))
    base = sim.indices.base_body_id

    def com_vel_x() -> float:
        mujoco.mj_subtreeVel(sim.model, sim.data)
        return float(sim.data.subtree_linvel[base, 0])

    v0, c0 = sim.ground_truth()[2][0], com_vel_x()
    force, duration = 50.0, 0.2
    sim.apply_push([force, 0.0, 0.0], duration_s=duration)
    run(sim, int(round(duration / C.CONTROL_DT)))
    assert not sim.push_active
    run(sim, 50)  # let the legs settle relative to the base
    expected = force * duration / sim.total_mass  # 0.6576 m/s
    assert sim.data.ncon == 0
    assert com_vel_x() - c0 == pytest.approx(expected, rel=1e-4)
    assert sim.ground_truth()[2][0] - v0 == pytest.approx(expected, rel=0.03)


def test_a_body_frame_push_turns_with_the_robot():
    """A push of (30, 0, 0) N in the heading frame on a robot yawed by 60 deg acts along
    (cos 60, sin 60) in the world, and follows the robot's yaw as it changes; the
    world-frame push stays put."""
    sim = Go2Simulator()
    sim.reset(initial="dropped", drop_height=1.0)
    sim.model.opt.gravity[:] = 0.0
    sim.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5))
    base = sim.indices.base_body_id
    free = sim.model.jnt_qposadr[sim.model.body_jntadr[base]]
    for yaw_deg in (60.0, -120.0):
        a = math.radians(yaw_deg)
        sim.data.qpos[free + 3:free + 7] = [math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)]
        mujoco.mj_forward(sim.model, sim.data)
        sim.apply_push([30.0, 0.0, 0.0], torque_world=(0.0, 0.0, 2.0), frame="body")
        sim.step_tick()
        np.testing.assert_allclose(sim.data.xfrc_applied[base],
                                   [30.0 * math.cos(a), 30.0 * math.sin(a), 0.0, 0.0, 0.0, 2.0], atol=0.05)
    sim.apply_push([30.0, 0.0, 0.0], frame="world")
    sim.step_tick()
    np.testing.assert_allclose(sim.data.xfrc_applied[base], [30.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="frame"):
        sim.apply_push([1.0, 0.0, 0.0], frame="base")


def test_garbage_commands_are_rejected_counted_and_the_previous_command_is_held():
    sim = Go2Simulator()
    good = MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=40.0, kd=1.0)
    assert sim.set_motor_command(good) == (True, "")
    nan_q = dataclasses.replace(good, q=np.where(np.arange(12) == 4, np.nan, good.q))
    inf_tau = dataclasses.replace(good, tau=np.full(12, np.inf))
    huge_kp = dataclasses.replace(good, kp=np.full(12, 1e6))
    short = dataclasses.replace(good, dq=np.zeros(11))
    text = dataclasses.replace(good, kd=["a"] * 12)
    far_q = dataclasses.replace(good, q=good.q + np.r_[np.zeros(11), 3.0])
    fast = dataclasses.replace(good, dq=np.full(12, 100.0))
    strong = dataclasses.replace(good, tau=np.full(12, 100.0))
    bad = [nan_q, inf_tau, huge_kp, short, text, far_q, fast, strong]
    for i, cmd in enumerate(bad, start=1):
        ok, reason = sim.set_motor_command(cmd)
        assert not ok and reason
        assert sim.rejected_commands == i
    for name in ("q", "dq", "kp", "kd", "tau", "mode"):
        np.testing.assert_array_equal(getattr(sim.command, name), getattr(good, name))
    sim.step_tick()  # nothing crashes and the held command drives the motors
    assert np.all(np.isfinite(sim.read_state().tau_est))


def test_validator_accepts_damping_with_q_outside_the_range():
    # q = 0 is outside the calf range, but with kp = 0 it is unused.
    assert validate_motor_command(MotorCommand.damping(5.0)) == (True, "")


def test_validator_names_the_field_also_where_the_target_is_unused():
    damping = MotorCommand.damping(5.0)
    nan_unused_q = dataclasses.replace(damping, q=np.where(np.arange(12) == 2, np.nan, damping.q))
    assert validate_motor_command(nan_unused_q) == (False, "q: NaN or inf at motor 2")
    half_mode = dataclasses.replace(damping, mode=np.where(np.arange(12) == 7, 0.5, damping.mode))
    assert validate_motor_command(half_mode) == (False, "mode[7] = 0.5: not 0 or 1")
    good = MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=40.0, kd=1.0)
    edge = dataclasses.replace(good, q=good.q + np.r_[np.zeros(11), 0.0])
    edge.q[11] = C.JOINT_UPPER_LIMITS[11] + 0.1  # on the widened bound: accepted
    assert validate_motor_command(edge) == (True, "")
    edge.q[11] += 1e-9
    ok, reason = validate_motor_command(edge)
    assert not ok and reason.startswith("q[11] = ")


def test_motor_law_is_pd_plus_feedforward_clamped_per_physics_step():
    sim = Go2Simulator()
    sim.reset(initial="standing")
    state = sim.read_state()
    rng = np.random.default_rng(4)
    cmd = MotorCommand(
        q=C.DEFAULT_JOINT_POSITIONS + rng.uniform(-0.3, 0.3, 12),
        dq=rng.uniform(-1.0, 1.0, 12),
        kp=np.full(12, 150.0),
        kd=np.full(12, 2.0),
        tau=rng.uniform(-3.0, 3.0, 12),
    )
    assert sim.set_motor_command(cmd)[0]
    sim.step_tick()  # physics_dt = control dt: one physics step from the read state
    raw = cmd.tau + cmd.kp * (cmd.q - state.q) + cmd.kd * (cmd.dq - state.dq)
    expected = np.clip(raw, -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
    assert np.any(np.abs(raw) > C.TORQUE_LIMITS)  # some motors saturate
    np.testing.assert_allclose(sim.read_state().tau_est, expected, atol=1e-9)


def test_damping_mode_and_command_timeout():
    cfg = SimulatorConfig(command_timeout_s=0.01, damping_kd=4.0)
    sim = Go2Simulator(cfg)
    assert sim.damping_active  # after reset
    sim.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=40.0, kd=1.0))
    assert not sim.damping_active
    run(sim, 5)  # 10 ms: still within the timeout
    assert not sim.damping_active
    sim.step_tick()
    assert sim.damping_active and sim.command_timeouts == 1
    np.testing.assert_array_equal(sim.command.kp, np.zeros(12))
    np.testing.assert_array_equal(sim.command.kd, np.full(12, 4.0))


def test_one_millisecond_physics_runs_two_steps_per_tick_and_stands():
    sim = Go2Simulator(SimulatorConfig(scene=SceneConfig(physics_dt=0.001)))
    assert sim.config.substeps == 2 and sim.model.opt.timestep == 0.001
    sim.set_motor_command(stand_command(sim.total_mass))
    heights = run(sim, TICKS_PER_S)
    assert sim.physics_steps == 2 * TICKS_PER_S
    assert sim.read_state().stamp == pytest.approx(1.0)
    assert abs(heights[-1] - standing_base_height()) < 0.01


def test_same_seed_and_commands_give_bit_identical_trajectories():
    noise = NoiseConfig(joint_pos_std=0.01, joint_vel_std=0.1, joint_torque_std=0.1, gyro_std=0.01,
                        gyro_bias_std=0.01, acc_std=0.1, acc_bias_std=0.05, orientation_std=0.01,
                        foot_force_std=1.0)
    cfg = SimulatorConfig(noise=noise, scene=SceneConfig(terrain=TerrainConfig(kind="uneven")))
    sim_a, sim_b = Go2Simulator(cfg), Go2Simulator(cfg)
    a = scripted_trajectory(sim_a, seed=11)
    assert np.array_equal(a, scripted_trajectory(sim_b, seed=11))
    assert np.array_equal(a, scripted_trajectory(sim_a, seed=11))  # reset restores everything
    assert not np.array_equal(a, scripted_trajectory(sim_b, seed=12))  # the seed drives the noise


def test_friction_setter_decides_whether_the_robot_slides_down_a_slope():
    """Lying on a 15 deg slope (low, so it cannot tip), the robot holds if mu > tan 15 deg
    = 0.27 and slides down otherwise."""
    cfg = SimulatorConfig(scene=SceneConfig(terrain=TerrainConfig(kind="slope", slope_deg=15.0)))
    sim = Go2Simulator(cfg)
    drift = {}
    for mu in (1.0, 0.1):
        sim.reset(initial="lying")  # damping mode
        sim.set_friction(mu)
        run(sim, TICKS_PER_S)  # settle onto the plane (legs fold under damping)
        start = sim.ground_truth()[0]
        run(sim, TICKS_PER_S // 2)
        drift[mu] = sim.ground_truth()[0][0] - start[0]
    assert abs(drift[1.0]) < 0.005
    # Sliding: at least g (sin - mu cos) t^2 / 2 = 0.2 m along the slope in 0.5 s.
    assert drift[0.1] < -0.15


def test_divergence_resets_to_damping_instead_of_crashing(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to MUJOCO_LOG.TXT in the cwd
    sim = Go2Simulator()
    sim.set_motor_command(stand_command(sim.total_mass))
    run(sim, 10)
    sim.apply_push([1e30, 0.0, 0.0])  # absurd force: NaN/huge accelerations
    sim.step_tick()
    assert sim.divergences == 1 and sim.damping_active
    pos, quat, _, _ = sim.ground_truth()
    assert np.all(np.isfinite(pos)) and pos[2] == pytest.approx(standing_base_height())
    assert sim.tick == 11  # the clock keeps counting
    run(sim, 10)
    assert sim.divergences == 1


def test_config_round_trips_through_flat_ros_parameters():
    from go2_common.config import config_from_dict, flatten, unflatten

    cfg = SimulatorConfig(
        scene=SceneConfig(terrain=TerrainConfig(kind="uneven", uneven_seed=5), payload_offset_base=(0.0, 0.0, 0.05)),
        command_timeout_s=0.1, noise=NoiseConfig(gyro_std=0.01),
    )
    assert config_from_dict(SimulatorConfig, unflatten(flatten(cfg))) == cfg
    with pytest.raises(ValueError):
        SimulatorConfig(scene=SceneConfig(physics_dt=0.0015))  # does not divide the 2 ms tick


def test_start_yaw_and_motor_strength_from_the_scenario():
    """start:yaw turns the spawned base about world z; motors:strength scales the torque
    the motor law gives (a pure damping command: tau = -kd dq)."""
    from sim_bridge_node.config import BridgeConfig, simulator_config

    sim = Go2Simulator(simulator_config(BridgeConfig(scenario="start:yaw=90+motors:strength=0.8")))
    sim.reset(initial="standing")
    w, x, y, z = sim.data.xquat[sim.indices.base_body_id]
    assert math.degrees(math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))) == pytest.approx(90.0, abs=1e-6)
    sim.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=0.0, kd=2.0))
    qvel = sim.indices.joint_qvel_adr
    sim.data.qvel[qvel] = 1.0
    sim.step_tick()
    nominal = Go2Simulator(simulator_config(BridgeConfig(scenario="flat")))
    nominal.reset(initial="standing")
    nominal.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=0.0, kd=2.0))
    nominal.data.qvel[qvel] = 1.0
    nominal.step_tick()
    # One physics step per tick (physics_dt = the 2 ms tick): its torque is -kd * 1 rad/s
    # on every motor, x0.8 with the scenario.
    ctrl = sim.indices.actuator_ids
    np.testing.assert_allclose(sim.data.ctrl[ctrl] / nominal.data.ctrl[ctrl], 0.8, rtol=1e-9)
