"""Training environment: shapes, determinism, termination, feed-forward torque, the LLC law, DR."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import torch

from go2_common import constants as C
from policy_node.action import action_to_joint_targets
from policy_node.env import EnvConfig, ObservationNoiseConfig, RandomizationConfig, build_training_model
from policy_node.observation import OBS_SLICES


def test_reset_and_step_shapes(make_env):
    env = make_env(num_envs=5)
    obs = env.get_observations()
    assert obs["policy"].shape == (5, 65) and obs["policy"].dtype == torch.float32
    assert env.num_actions == 12 and env.max_episode_length == 1000  # 20 s / 0.02 s
    o, r, d, extras = env.step(torch.zeros(5, 12))
    assert o["policy"].shape == (5, 65) and r.shape == (5,) and d.shape == (5,)
    assert extras["time_outs"].shape == (5,) and extras["time_outs"].dtype == torch.bool
    assert torch.isfinite(o["policy"]).all() and torch.isfinite(r).all()
    assert set(k for k in extras["log"] if k.startswith("Reward/")) >= {"Reward/lin_vel_tracking",
                                                                      "Reward/total_per_step"}
    assert (env.episode_length_buf == 1).all()
    env.episode_length_buf = torch.full((5,), 7)
    assert (env.episode_length_buf == 7).all()


def test_observation_carries_reference_and_previous_action(make_env, reference):
    env = make_env(num_envs=3, noise=ObservationNoiseConfig(enabled=False))
    a = torch.full((3, 12), 0.2)
    o, *_ = env.step(a)
    obs = o["policy"].numpy()
    np.testing.assert_allclose(obs[:, OBS_SLICES["previous_action"]], 0.2, atol=1e-6)
    ref = reference.lookup(env.command_index, env.phase_step)
    np.testing.assert_allclose(obs[:, OBS_SLICES["ref_joint_pos"]], ref.q_ref - C.DEFAULT_JOINT_POSITIONS,
                               atol=1e-6)
    np.testing.assert_allclose(obs[:, OBS_SLICES["ref_contact"]], ref.contact)
    np.testing.assert_allclose(obs[:, OBS_SLICES["phase_time_left"]], 5.0 * ref.phase_time_left, atol=1e-6)
    np.testing.assert_allclose(obs[:, OBS_SLICES["command"]],
                               reference.commands[env.command_index] * [2.0, 2.0, 0.25], atol=1e-6)


@pytest.mark.parametrize("nthread", [0, 2])
def test_determinism_with_a_seed(make_env, nthread):
    actions = [torch.from_numpy(np.random.default_rng(k).normal(0.0, 0.5, (6, 12))).float() for k in range(8)]
    runs = []
    for _ in range(2):
        env = make_env(num_envs=6, seed=11, nthread=nthread)
        outs = [env.step(a) for a in actions]
        runs.append((env.physics_state.copy(), [o[0]["policy"].numpy().copy() for o in outs],
                     [o[1].numpy().copy() for o in outs]))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    for x, y in zip(runs[0][1] + runs[0][2], runs[1][1] + runs[1][2]):
        np.testing.assert_array_equal(x, y)
    other = make_env(num_envs=6, seed=12, nthread=nthread)
    assert not np.array_equal(other.get_observations()["policy"].numpy(), runs[0][1][0])


def test_termination_on_fall(make_env):
    env = make_env(num_envs=3)
    s = env.physics_state
    adr = env._bq  # base qpos start in the state vector
    s[0, adr:adr + 3] = [0.0, 0.0, 0.12]       # lying low
    s[1, adr + 3:adr + 7] = [0.0, 1.0, 0.0, 0.0]  # upside down (roll pi), at standing height
    _, _, done, extras = env.step(torch.zeros(3, 12))
    assert done.tolist() == [1, 1, 0]
    assert not extras["time_outs"].any()
    assert extras["log"]["Episode/fall_rate"] == pytest.approx(2 / 3)
    # The fallen envs were reset: standing again, episode restarted.
    assert env.base_height()[:2].min() > 0.3 and env.episode_length_buf[:2].tolist() == [0, 0]


def test_time_out(make_env):
    env = make_env(num_envs=2, episode_length_s=0.1)
    for k in range(4):
        _, _, done, extras = env.step(torch.zeros(2, 12))
        assert not done.any()
    _, _, done, extras = env.step(torch.zeros(2, 12))
    assert done.all() and extras["time_outs"].all()


@pytest.mark.parametrize("method", ["ours", "baseline", "baseline_dr"])
def test_feedforward_torque_only_for_ours(make_env, reference, method):
    env = make_env(method=method, num_envs=4)
    cmd, phase = env.command_index.copy(), env.phase_step.copy()
    state = env.physics_state.copy()
    raw = np.random.default_rng(0).normal(0.0, 0.3, (4, 12))
    env.step(torch.from_numpy(raw).float())
    expected = np.clip(reference.lookup(cmd, phase).tau_ff, -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
    assert np.abs(expected).max() > 1.0  # the synthetic trot carries real torques
    if method == "ours":
        np.testing.assert_allclose(env.applied_tau_ff, expected)
    else:
        np.testing.assert_array_equal(env.applied_tau_ff, 0.0)
    # The control of the step realises a + tau_ff / Kp, so that the actuator gives the LLC law.
    targets = action_to_joint_targets(raw.astype(np.float32).astype(np.float64))
    np.testing.assert_allclose(env.joint_targets, targets)
    np.testing.assert_allclose(env._control[:, 0], targets + env.applied_tau_ff / 28.0)
    # Re-run env 0's first physics step by hand: MuJoCo's actuator force is the LLC torque.
    m = env.model_of(0)
    d = mujoco.MjData(m)
    mujoco.mj_setState(m, d, state[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    d.ctrl[:] = env._control[0, 0]
    mujoco.mj_forward(m, d)
    q, dq = state[0, env._jq], state[0, env._jv]
    llc = np.clip(28.0 * (targets[0] - q) - 1.0 * dq + env.applied_tau_ff[0], -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
    np.testing.assert_allclose(d.actuator_force, llc, atol=1e-9)


def test_training_model_llc_law_and_torque_clamp():
    m = build_training_model(0.005)
    assert m.nsensor == 0 and m.nu == 12 and m.opt.timestep == 0.005
    np.testing.assert_allclose(m.actuator_gainprm[:, 0], 28.0)
    np.testing.assert_allclose(m.actuator_biasprm[:, :3], np.tile([0.0, -28.0, -1.0], (12, 1)))
    np.testing.assert_allclose(m.actuator_forcerange[:, 1], C.TORQUE_LIMITS)
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    d.qvel[6:] = np.linspace(-3, 3, 12)
    d.ctrl[:] = C.DEFAULT_JOINT_POSITIONS + np.linspace(-0.5, 3.0, 12)  # last ones saturate
    mujoco.mj_forward(m, d)
    expect = np.clip(28.0 * (d.ctrl - d.qpos[7:]) - d.qvel[6:], -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
    np.testing.assert_allclose(d.actuator_force, expect, atol=1e-9)
    assert np.any(np.abs(expect) == C.TORQUE_LIMITS)


def test_domain_randomisation_per_method(make_env):
    ours = make_env(method="ours", num_envs=16, num_models=16)
    dr = make_env(method="baseline_dr", num_envs=16, num_models=16)
    for env in (ours, dr):
        mu = np.array([env.friction_of(i) for i in range(16)])
        assert mu.min() >= 0.5 and mu.max() <= 1.25 and np.ptp(mu) > 0.1
        assert env.model_of(3).geom_friction[env.idx.ground_geom_id, 0] == pytest.approx(env.friction_of(3))
    assert ours.cfg.randomization.max_push_vel == 1.0 and dr.cfg.randomization.max_push_vel == 1.5
    assert all(ours.added_mass_of(i) == 0.0 for i in range(16))
    added = np.array([dr.added_mass_of(i) for i in range(16)])
    assert added.min() >= -1.0 and added.max() <= 3.0 and np.ptp(added) > 0.5
    base = dr.idx.base_body_id
    assert dr.model_of(5).body_mass[base] == pytest.approx(ours.model.body_mass[base] + dr.added_mass_of(5))
    assert dr.cfg.feedforward is False and ours.cfg.feedforward is True
    # Joint damping, all methods: 0.1 (Unitree's MJCF) to 2 (Menagerie's) on the 12 leg dofs;
    # the free joint's 6 dofs keep the model's 0.
    for env in (ours, dr):
        damping = np.array([env.joint_damping_of(i) for i in range(16)])
        assert damping.min() >= 0.1 and damping.max() <= 2.0 and np.ptp(damping) > 0.5
        model = env.model_of(7)
        np.testing.assert_array_equal(model.dof_damping[6:], env.joint_damping_of(7))
        np.testing.assert_array_equal(model.dof_damping[:6], 0.0)
    fixed = make_env(num_envs=4, randomization=RandomizationConfig(joint_damping_range=None))
    assert all(fixed.joint_damping_of(i) == 2.0 for i in range(4))
    with pytest.raises(ValueError, match="joint_damping_range"):
        EnvConfig(randomization=RandomizationConfig(joint_damping_range=(1.0, 0.5)))


def test_pushes_set_the_base_velocity(make_env):
    env = make_env(num_envs=8, randomization=RandomizationConfig(push_interval_s=0.04))
    env.step(torch.zeros(8, 12))
    _, _, done, _ = env.step(torch.zeros(8, 12))  # step 2: push
    v = env.physics_state[:, env._bv:env._bv + 2]
    alive = ~done.numpy().astype(bool)
    assert np.all(np.abs(v[alive]) <= 1.0) and np.abs(v[alive]).max() > 0.3


def test_config_checks():
    with pytest.raises(ValueError):
        EnvConfig(physics_dt=0.005, substeps=5)
    with pytest.raises(ValueError):
        EnvConfig(method="other")
    assert EnvConfig(physics_dt=0.002, substeps=10).policy_dt == pytest.approx(0.02)


def test_sustained_forces_push_the_base_and_ours_gets_their_compensation(make_env, reference):
    from policy_node.quaternions import quat_to_rotation_matrix
    from policy_node.sustained_force import SustainedForceConfig, static_force_compensation

    off = make_env(num_envs=4, seed=2, randomization=RandomizationConfig(max_push_vel=0.0))
    assert off.forces is None and off._control.shape[-1] == off.model.nu  # the paper's default
    forces = SustainedForceConfig(max_n=60.0, probability=1.0)
    for method in ("ours", "baseline"):
        env = make_env(method=method, num_envs=4, seed=2,
                       randomization=RandomizationConfig(max_push_vel=0.0, sustained_force=forces))
        env.forces.force_heading[:] = [-60.0, 0.0]  # a backward push, held (no redraw)
        env.forces.interval_steps = 10**9
        env._ep_len[:] = 1
        state = env.physics_state.copy()
        cmd, phase = env.command_index.copy(), env.phase_step.copy()
        env.step(torch.zeros(4, 12))
        np.testing.assert_allclose(np.linalg.norm(env.applied_base_force, axis=1), 60.0)
        col = env._base_force_col
        np.testing.assert_allclose(env._control[:, :, col:col + 3],
                                   np.broadcast_to(env.applied_base_force[:, None, :], (4, env.cfg.substeps, 3)))
        ref = reference.lookup(cmd, phase)
        if method == "ours":
            quat = state[:, env._bq + 3:env._bq + 7]
            dtau, _ = static_force_compensation(state[:, env._jq], quat_to_rotation_matrix(quat),
                                                ref.contact > 0.5, env.applied_base_force)
            expected = np.clip(ref.tau_ff + dtau, -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
            np.testing.assert_allclose(env.applied_tau_ff, expected)
            assert np.abs(dtau).max() > 0.5
        else:
            np.testing.assert_array_equal(env.applied_tau_ff, 0.0)
            # Same start, same action, no force: the push slows the base by about F / m * dt.
            off._state[:] = state
            off._cmd_idx[:], off._phase[:] = cmd, phase
            off.step(torch.zeros(4, 12))
            dv = env.last_base_lin_vel_body[:, 0] - off.last_base_lin_vel_body[:, 0]
            assert np.all((dv < -0.03) & (dv > -0.15)), dv  # -60 N / 15.2 kg * 0.02 s = -0.079


def test_anchored_stance_references_are_the_ik_of_the_touchdown_feet(make_env, reference):
    """With ``stance_reference="anchored"`` a stance leg's reference is the IK of where its
    foot touched down, relative to the present base: right after a reset (the feet are
    the anchors) it is the leg's own joint angles; swing legs keep the dataset's."""
    env = make_env(num_envs=6, seed=4, stance_reference="anchored", noise=ObservationNoiseConfig(enabled=False))
    obs = env.get_observations()["policy"].numpy()
    ref = reference.lookup(env.command_index, env.phase_step)
    stance = np.repeat(ref.contact > 0.5, 3, axis=1)
    q = env.physics_state[:, env._jq]
    got = obs[:, OBS_SLICES["ref_joint_pos"]] + C.DEFAULT_JOINT_POSITIONS
    np.testing.assert_allclose(got[stance], q[stance], atol=1e-5)        # float32 observation
    np.testing.assert_allclose(got[~stance], ref.q_ref[~stance], atol=1e-5)
    dataset = make_env(num_envs=6, seed=4, noise=ObservationNoiseConfig(enabled=False))
    plain = dataset.get_observations()["policy"].numpy()[:, OBS_SLICES["ref_joint_pos"]] + C.DEFAULT_JOINT_POSITIONS
    np.testing.assert_allclose(plain, ref.q_ref, atol=1e-5)
    with pytest.raises(ValueError, match="stance_reference"):
        EnvConfig(stance_reference="measured")


@pytest.mark.parametrize("damping_range", [None, (0.1, 2.0)])
def test_velocity_feedforward_adds_kd_plus_joint_damping_times_dq_ref(damping_range):
    """(Kd + D) dq_ref more tau_ff: Kd = 1 (the LLC's), D the joints' damping of each env's
    model (the MJCF's 2 N m s/rad, or the env's draw); stance legs with anchored
    references take their own joint velocity."""
    from policy_node.env import Go2TrackingEnv, RandomizationConfig
    from policy_node.reference import ReferenceTable, synthetic_reference_arrays

    arrays = synthetic_reference_arrays()
    arrays["dq_ref"] = np.random.default_rng(1).uniform(-3.0, 3.0, arrays["dq_ref"].shape).astype(np.float32)
    reference = ReferenceTable.from_arrays(arrays)
    make = lambda **kw: Go2TrackingEnv(EnvConfig(  # noqa: E731
        method="ours", num_envs=4, seed=6, num_models=4,
        randomization=RandomizationConfig(joint_damping_range=damping_range), **kw), reference)
    state = None
    for rule in ("dataset", "anchored"):
        env = make(velocity_feedforward=True, stance_reference=rule)
        plain = make(stance_reference=rule)
        state = env.physics_state.copy() if state is None else state
        env._state[:] = state
        plain._state[:] = state
        plain._cmd_idx[:], plain._phase[:] = env.command_index, env.phase_step
        ref = reference.lookup(env.command_index.copy(), env.phase_step.copy())
        env.step(torch.zeros(4, 12))
        plain.step(torch.zeros(4, 12))
        dq_ref = ref.dq_ref.copy()
        if rule == "anchored":
            stance = np.repeat(ref.contact > 0.5, 3, axis=1)
            dq_ref[stance] = state[:, env._jv][stance]
        damping = np.array([float(env.model_of(i).dof_damping[6]) for i in range(4)])
        if damping_range is None:
            np.testing.assert_array_equal(damping, 2.0)
        else:
            assert np.all((damping >= 0.1) & (damping <= 2.0)) and np.ptp(damping) > 0.1
        expected = np.clip(ref.tau_ff + (1.0 + damping)[:, None] * dq_ref, -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
        np.testing.assert_allclose(env.applied_tau_ff, expected, atol=1e-9)
        np.testing.assert_allclose(plain.applied_tau_ff, np.clip(ref.tau_ff, -C.TORQUE_LIMITS, C.TORQUE_LIMITS))
        assert np.abs(env.applied_tau_ff - plain.applied_tau_ff).max() > 1.0
        env.close()
        plain.close()
    with pytest.raises(ValueError, match="ours only"):
        EnvConfig(method="baseline", velocity_feedforward=True)
