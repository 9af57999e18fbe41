"""Vectorised MuJoCo training environment of the motion-tracking policy (CPU, ``mujoco.rollout``).

N robots on the Go2 MJCF of ``go2_common.scene`` (flat ground), stepped in one
``mujoco.rollout`` call per policy step across ``nthread`` threads; observations
(``observation.py``, the node's own builder) and rewards (``rewards.py``) in numpy.
Implements rsl-rl-lib's ``VecEnv`` interface (torch tensors in and out, CPU).

Physics and the low-level controller
------------------------------------
Policy step 0.02 s = ``substeps`` x ``physics_dt`` (default 4 x 0.005 s; 10 x
0.002 s is the bridge's rate, about 2.5x slower).  The paper's LLC,
``tau = clip(Kp (a - q) - Kd dq + tau_ff, +-tau_max)``, must be recomputed every
physics step, but a rollout takes its controls per call.  So the training model
(``build_training_model``) replaces the MJCF's torque motors by MuJoCo *position*
actuators with ``gainprm[0] = Kp = 28`` and ``biasprm = (0, -Kp, -Kd) = (0, -28, -1)``
and the MJCF's torque limits as ``forcerange``: the actuator force
``Kp ctrl - Kp q - Kd dq``, clamped, is recomputed by MuJoCo at every physics
step.  With ``ctrl = a + tau_ff / Kp`` it equals the LLC law exactly, including
the clamp of the *sum* to the torque limit as the Go2 motor driver (the bridge's
``motor_torque``) applies it; ``a`` is clipped to the joint range and ``tau_ff``
to the torque limits as the LLC does.  Same bodies, joints (damping, armature,
friction loss), contacts and solver as the bridge's model; only the sensors (not
read in training) and the ground texture are removed.

Ours vs baselines: ``ours`` adds the dataset's ``tau_ff`` for each env's command
and phase (held over the policy step: the dataset's resolution is the policy
step); ``baseline`` / ``baseline_dr`` use ``tau_ff = 0`` with the same
observation and rewards (the paper's ablation).

Episodes and randomisation (the paper's Domain Randomization table; legged_gym
elsewhere)
--------------------------------------------------------------------------------
* Episode 20 s (1000 steps; ``time_outs`` reported to PPO for bootstrapping).
  Termination on a fall: base height < ``min_base_height_m``, projected gravity z
  > ``max_projected_gravity_z`` (tilt > ~45 deg), or a diverged simulation.
* Reset: default pose + uniform joint noise, standing height + a small drop,
  small random base velocity; command drawn uniformly from the dataset's grid
  (resampled every ``command_resample_s``, legged_gym's 10 s); random gait phase.
* Friction: per env uniform in [0.5, 1.25] (all methods).  Added base mass
  [-1, 3] kg: Baseline-DR only.  Both live in a pool of ``num_models`` model
  copies drawn once at start, each shared by N / num_models consecutive envs
  (legged_gym too draws them once per env, at env creation).
* Pushes: every ``push_interval_s`` (legged_gym's 15 s) the base xy velocity of
  every env is set to uniform in +-max push velocity (1 m/s; 1.5 m/s for
  Baseline-DR), as legged_gym's ``push_robots``.
* Observation noise (legged_gym's noise scales, uniform): angular velocity
  0.2 rad/s, gravity 0.05, joint position 0.01 rad, joint velocity 1.5 rad/s,
  added to the inputs of the observation builder.

Reference: ``ReferenceTable`` (the CCMPC dataset), looked up by the env's command
index and integer phase step; the dataset step must equal the policy step.

Evaluation hooks (``evaluate.py``; the defaults keep training unchanged):
``fixed_command`` gives every env that grid command, at every reset, and turns
command resampling off; ``RandomizationConfig(max_push_vel=0)`` turns pushes off and
``friction_range=(mu, mu)`` fixes the friction.  After each ``step`` the attributes
``last_base_lin_vel_body`` (m/s) / ``last_base_ang_vel_body`` (rad/s), (N, 3), hold
the true base velocity in the body frame at the end of the physics step, *before*
done envs are reset.
"""

from __future__ import annotations

import copy
import dataclasses
from typing import Literal

import mujoco
import numpy as np
import torch
from mujoco import rollout as mj_rollout
from rsl_rl.env import VecEnv
from tensordict import TensorDict

from go2_common import constants as C
from go2_common import controllers
from go2_common import leg_kinematics
from go2_common.controllers import POLICY_CONTROLLERS
from go2_common import scene
from go2_common.mujoco_indexing import actuator_name, build_indices
from policy_node.action import ActionConfig, action_to_joint_targets, clip_raw_action
from policy_node.observation import OBS_DIM, OBS_SLICES, ObservationConfig, build_observation_batch
from policy_node.quaternions import quat_rotate_inverse, quat_to_rotation_matrix, quat_yaw
from policy_node.reference import ReferenceTable
from policy_node.rewards import RewardConfig, RewardState, compute_rewards
from policy_node.sustained_force import SustainedForceConfig, SustainedForceSchedule, static_force_compensation

METHODS = POLICY_CONTROLLERS

_FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
_CTRL = mujoco.mjtState.mjSTATE_CTRL.value
_CTRL_XFRC = _CTRL | mujoco.mjtState.mjSTATE_XFRC_APPLIED.value


@dataclasses.dataclass
class RandomizationConfig:
    """Domain randomisation (the paper's table; ``None`` fields take the method's value)."""

    friction_range: tuple[float, float] = (0.5, 1.25)
    #: Added base mass range, kg (Baseline-DR: (-1, 3); others: none).
    added_mass_range: tuple[float, float] | None = None
    #: Max push velocity, m/s (1 for Ours/Baseline, 1.5 for Baseline-DR); 0 disables pushes.
    max_push_vel: float | None = None
    #: Viscous damping of the 12 leg joints, N m s/rad, uniform per pool model (all methods).
    #: The Go2 MJCFs disagree: MuJoCo Menagerie's (the bridge's) says 2, Unitree's own 0.1,
    #: legged_gym's URDF none; a policy trained at one value alone fails at the other
    #: (docs/robot.md).  None keeps the model's 2.
    joint_damping_range: tuple[float, float] | None = (C.ROBOT_JOINT_DAMPING, C.JOINT_DAMPING)
    push_interval_s: float = 15.0
    #: Sustained horizontal forces on the base (``sustained_force.py``; off by default).
    sustained_force: SustainedForceConfig = dataclasses.field(default_factory=SustainedForceConfig)


#: The paper's Domain Randomization table: (added mass range, max push velocity) per method.
METHOD_RANDOMIZATION = {
    "ours": ((0.0, 0.0), 1.0),
    "baseline": ((0.0, 0.0), 1.0),
    "baseline_dr": ((-1.0, 3.0), 1.5),
}


@dataclasses.dataclass
class ObservationNoiseConfig:
    """Uniform observation noise on the builder's inputs (legged_gym's scales, physical units)."""

    enabled: bool = True
    level: float = 1.0
    ang_vel: float = 0.2
    gravity: float = 0.05
    joint_pos: float = 0.01
    joint_vel: float = 1.5


@dataclasses.dataclass
class EnvConfig:
    method: Literal["ours", "baseline", "baseline_dr"] = "ours"
    num_envs: int = 1024
    seed: int = 0
    #: Physics step, s, and physics steps per policy step (their product must be 0.02 s).
    physics_dt: float = 0.005
    substeps: int = 4
    #: Rollout threads (0: the calling thread).
    nthread: int = 2
    #: Model copies carrying the randomised friction / mass (see the module docstring).
    num_models: int = 64
    episode_length_s: float = 20.0
    command_resample_s: float = 10.0
    #: (vx m/s, vy m/s, wz rad/s) for every env, no resampling (evaluation); must be a grid
    #: command of the dataset.  None: random grid commands (training).
    fixed_command: tuple[float, float, float] | None = None
    random_initial_phase: bool = True
    init_joint_noise_rad: float = 0.1
    init_base_vel_noise: float = 0.1
    spawn_height_offset_m: float = 0.02
    min_base_height_m: float = 0.18
    max_projected_gravity_z: float = -0.7
    kp: float = C.LLC_KP
    kd: float = C.LLC_KD
    #: Stance legs' reference joint positions (observation and joint tracking reward):
    #: "dataset" (the dataset's q_ref at the command and phase) or "anchored" (IK of each
    #: stance foot's touchdown position relative to the simulated base, the reference the
    #: online CCMPC gives with ``joint_reference_base: measured``; swing legs keep the
    #: dataset's).  See docs/training.md.
    stance_reference: Literal["dataset", "anchored"] = "dataset"
    #: Ours only: the LLC's velocity reference of ``mpc_pd`` (``llc.ours_velocity_reference``):
    #: ``Kd (dq_ref - dq)`` instead of ``-Kd dq`` and ``D dq_ref`` against the joints'
    #: damping, i.e. ``(Kd + D) dq_ref`` more feed-forward.  ``dq_ref`` is the dataset's;
    #: with anchored stance references a stance leg's is its own joint velocity (the
    #: online MPC's ``dq_ref`` of a foot that does not slip).  Beyond the paper's LLC.
    velocity_feedforward: bool = False
    randomization: RandomizationConfig = dataclasses.field(default_factory=RandomizationConfig)
    noise: ObservationNoiseConfig = dataclasses.field(default_factory=ObservationNoiseConfig)
    observation: ObservationConfig = dataclasses.field(default_factory=ObservationConfig)
    action: ActionConfig = dataclasses.field(default_factory=ActionConfig)
    rewards: RewardConfig = dataclasses.field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.velocity_feedforward and self.method != "ours":
            raise ValueError("velocity_feedforward is part of the MPC feed-forward: ours only")
        if self.stance_reference not in ("dataset", "anchored"):
            raise ValueError(f"stance_reference must be 'dataset' or 'anchored', got {self.stance_reference!r}")
        if self.num_envs < 1 or self.substeps < 1 or self.num_models < 1 or self.nthread < 0:
            raise ValueError("num_envs, substeps, num_models must be >= 1 and nthread >= 0")
        if abs(self.physics_dt * self.substeps - C.POLICY_DT) > 1e-9:
            raise ValueError(f"physics_dt x substeps must be the policy step {C.POLICY_DT} s")
        mass, push = METHOD_RANDOMIZATION[self.method]
        r = self.randomization
        if r.added_mass_range is None:
            r.added_mass_range = mass
        if r.max_push_vel is None:
            r.max_push_vel = push
        if r.joint_damping_range is not None:
            lo, hi = map(float, r.joint_damping_range)
            if not 0.0 <= lo <= hi:
                raise ValueError(f"joint_damping_range must satisfy 0 <= low <= high, got {r.joint_damping_range}")

    @property
    def feedforward(self) -> bool:
        """Whether the LLC adds the reference tau_ff (Ours) or not (the baselines)."""
        return controllers.spec(self.method).feedforward

    @property
    def policy_dt(self) -> float:
        return self.physics_dt * self.substeps

    @property
    def max_episode_length(self) -> int:
        return int(round(self.episode_length_s / self.policy_dt))


def build_training_model(physics_dt: float = 0.005, kp: float = C.LLC_KP, kd: float = C.LLC_KD) -> mujoco.MjModel:
    """The bridge's flat scene with position actuators (the LLC law) and without sensors.

    Actuator ``i`` (motor order) has ``gainprm[0] = kp``, ``biasprm[:3] = (0, -kp, -kd)``,
    unlimited ctrl and ``forcerange = +-TORQUE_LIMITS[i]`` (see the module docstring).
    """
    spec = scene.build_scene_spec(scene.SceneConfig(physics_dt=physics_dt))
    for sensor in list(spec.sensors):
        spec.delete(sensor)
    for geom in spec.geoms:
        geom.material = ""
    for material in list(spec.materials):
        spec.delete(material)
    for texture in list(spec.textures):
        spec.delete(texture)
    limits = {actuator_name(j): lim for j, lim in zip(C.JOINT_NAMES, C.TORQUE_LIMITS)}
    for act in spec.actuators:
        lim = float(limits[act.name])
        act.set_to_position(kp=float(kp), kv=float(kd))
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-lim, lim]
    return spec.compile()


def training_model_indices(model: mujoco.MjModel):
    """``build_indices`` of the full scene, checked against the (sensor-less) training model.

    The training model has the scene's bodies and joints, so its qpos / qvel
    addresses are the scene's; only the sensor addresses do not apply.
    """
    idx = build_indices(scene.build_scene(scene.SceneConfig(physics_dt=float(model.opt.timestep))))
    own = np.array([model.jnt_qposadr[model.joint(n).id] for n in C.JOINT_NAMES])
    if not np.array_equal(own, idx.joint_qpos_adr) or model.body("base").id != idx.base_body_id:
        raise RuntimeError("training model and scene disagree on the joint layout")
    return idx


class Go2TrackingEnv(VecEnv):
    """The training environment (see the module docstring); rsl-rl-lib ``VecEnv``."""

    def __init__(self, config: EnvConfig, reference: ReferenceTable) -> None:
        self.cfg = config
        self.reference = reference
        if abs(reference.dt - config.policy_dt) > 1e-9:
            raise ValueError(f"dataset step {reference.dt} s != policy step {config.policy_dt} s")
        self.num_envs = n = config.num_envs
        self.num_actions = C.NUM_JOINTS
        self.num_obs = OBS_DIM
        self.device = "cpu"
        self.max_episode_length = config.max_episode_length
        self.rng = np.random.default_rng(config.seed)
        self._fixed_cmd = None if config.fixed_command is None else self._grid_index(config.fixed_command)

        self.model = build_training_model(config.physics_dt, config.kp, config.kd)
        self.idx = training_model_indices(self.model)
        self._nq, self._nv = self.model.nq, self.model.nv
        self._nstate = mujoco.mj_stateSize(self.model, _FULLPHYSICS)
        # FULLPHYSICS state = [time, qpos, qvel] for this model (no activations or plugins).
        if self._nstate != 1 + self._nq + self._nv:
            raise RuntimeError("unexpected physics state layout")
        self._qpos0 = 1
        self._qvel0 = 1 + self._nq
        self._jq = self._qpos0 + self.idx.joint_qpos_adr
        self._jv = self._qvel0 + self.idx.joint_qvel_adr
        self._bq = self._qpos0 + self.idx.base_qpos_adr
        self._bv = self._qvel0 + self.idx.base_qvel_adr
        self._base_body = self.idx.base_body_id
        self._nominal_base_mass = float(self.model.body_mass[self._base_body])
        self._build_model_pool()

        self._nthread = config.nthread
        self._datas = [mujoco.MjData(self.model) for _ in range(max(1, self._nthread))]
        self._rollout = mj_rollout.Rollout(nthread=self._nthread)
        #: Envs per thread-pool job (small jobs balance the threads on a shared machine).
        self._chunk_size = max(1, min(16, n // max(1, self._nthread)))

        # Buffers.
        self._state = np.zeros((n, self._nstate))
        self._out = np.zeros((n, config.substeps, self._nstate))
        forces = config.randomization.sustained_force
        self._control_spec = _CTRL_XFRC if forces.enabled else _CTRL
        # Control vector: ctrl (nu), then, with forces, xfrc_applied (nbody x [force, torque]).
        self._control = np.zeros((n, config.substeps, mujoco.mj_stateSize(self.model, self._control_spec)))
        self._base_force_col = self.model.nu + 6 * self._base_body
        self.forces = SustainedForceSchedule(forces, n, config.policy_dt, self.rng) if forces.enabled else None
        #: World-frame force on the base in the last step, N, (N, 3).
        self.applied_base_force = np.zeros((n, 3))
        #: Touchdown positions of the feet, world, m (N, 4, 3), and the reference contact they
        #: were taken with (``stance_reference == "anchored"``).
        self._anchor = np.zeros((n, 4, 3))
        self._anchor_contact = np.zeros((n, 4), dtype=bool)
        self._ep_len = np.zeros(n, dtype=np.int64)
        self._phase = np.zeros(n, dtype=np.int64)
        self._cmd_idx = np.zeros(n, dtype=np.int64)
        # Env i runs on pool model i * M // N: consecutive envs (one rollout chunk) share a
        # model, which keeps the model in the cache (about 30 % faster than a random pick).
        self._model_idx = (np.arange(n) * len(self._pool)) // n
        self._model_list: list[mujoco.MjModel] = [self._pool[i] for i in self._model_idx]
        #: Kd + the joints' own damping D of each env's model, (N, 12): the velocity
        #: feed-forward gain.  The LLC compensates the damping of the robot it runs on
        #: (``llc.mpc_pd_damping_compensation``), so training matches it per env.
        self._velocity_gain = config.kd + self.pool_joint_damping[self._model_idx][:, None] * np.ones(C.NUM_JOINTS)
        self._action = np.zeros((n, C.NUM_JOINTS))  # clipped raw action of the last step
        self._prev_action = np.zeros((n, C.NUM_JOINTS))
        self._prev_joint_vel = np.zeros((n, C.NUM_JOINTS))
        self._obs = np.zeros((n, OBS_DIM), dtype=np.float32)
        self._rew = np.zeros(n, dtype=np.float32)
        self._dones = np.zeros(n, dtype=np.int64)
        self._time_outs = np.zeros(n, dtype=bool)
        #: tau_ff added in the last step (N m, (N, 12)); zeros for the baselines.
        self.applied_tau_ff = np.zeros((n, C.NUM_JOINTS))
        #: True base velocity, body frame, after the last physics step and before resets:
        #: linear m/s and angular rad/s, (N, 3) each (see the module docstring).
        self.last_base_lin_vel_body = np.zeros((n, 3))
        self.last_base_ang_vel_body = np.zeros((n, 3))
        #: Joint targets a of the last step (rad, (N, 12)).
        self.joint_targets = np.tile(C.DEFAULT_JOINT_POSITIONS, (n, 1))
        self.common_step_counter = 0
        self._push_interval = max(1, int(round(config.randomization.push_interval_s / config.policy_dt)))
        self._resample_interval = max(1, int(round(config.command_resample_s / config.policy_dt)))
        self._home = self._home_state()
        self.reset()

    # ------------------------------------------------------------------ set-up

    def _build_model_pool(self) -> None:
        r = self.cfg.randomization
        m = min(self.cfg.num_models, self.num_envs)
        self.pool_friction = self.rng.uniform(*r.friction_range, size=m)
        self.pool_added_mass = self.rng.uniform(*r.added_mass_range, size=m)
        model_damping = self.model.dof_damping[self.idx.joint_qvel_adr]
        if not np.allclose(model_damping, model_damping[0]):
            raise RuntimeError("the training model's joints have unequal damping")
        # Drawn after friction and mass, so that a fixed seed keeps those draws.
        self.pool_joint_damping = (np.full(m, float(model_damping[0])) if r.joint_damping_range is None
                                   else self.rng.uniform(*r.joint_damping_range, size=m))
        scratch = mujoco.MjData(self.model)
        self._pool: list[mujoco.MjModel] = []
        for mu, dm, damping in zip(self.pool_friction, self.pool_added_mass, self.pool_joint_damping):
            mm = copy.copy(self.model)
            scene.set_ground_friction(mm, float(mu))
            mm.dof_damping[self.idx.joint_qvel_adr] = damping
            if dm != 0.0:
                mm.body_mass[self._base_body] = self._nominal_base_mass + float(dm)
                mujoco.mj_setConst(mm, scratch)
            self._pool.append(mm)

    def _grid_index(self, command) -> int:
        c = np.asarray(command, dtype=np.float64).reshape(3)
        i = int(self.reference.command_index(c))
        if not np.allclose(self.reference.commands[i], c, atol=1e-6):
            raise ValueError(f"fixed_command {c.tolist()} is not a grid command of the dataset "
                             f"(nearest {self.reference.commands[i].tolist()})")
        return i

    def _home_state(self) -> np.ndarray:
        d = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, d, self.model.key("home").id)
        mujoco.mj_forward(self.model, d)
        s = np.zeros(self._nstate)
        mujoco.mj_getState(self.model, d, s, _FULLPHYSICS)
        return s

    # ------------------------------------------------------------------ VecEnv

    @property
    def episode_length_buf(self) -> torch.Tensor:
        return torch.from_numpy(self._ep_len)

    @episode_length_buf.setter
    def episode_length_buf(self, value) -> None:
        self._ep_len[:] = np.asarray(torch.as_tensor(value).cpu().numpy(), dtype=np.int64)

    def get_observations(self) -> TensorDict:
        # A copy: PPO keeps the observation a step's action came from until after the next
        # step, which overwrites the env's buffer.
        obs = torch.from_numpy(self._obs.copy())
        return TensorDict({"policy": obs}, batch_size=[self.num_envs])

    def reset(self) -> TensorDict:
        """Reset every env; returns the observations."""
        self._reset_envs(np.arange(self.num_envs))
        self._compute_observations()
        return self.get_observations()

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        raw = np.asarray(actions.detach().cpu().numpy(), dtype=np.float64)
        rew_state, terms, terminated = self._physics_step(raw)
        self._time_outs[:] = (self._ep_len >= self.max_episode_length) & ~terminated
        done = terminated | self._time_outs
        self._dones[:] = done
        self.common_step_counter += 1
        self._apply_pushes(~done)
        self._resample_commands(~done)
        done_ids = np.flatnonzero(done)
        if done_ids.size:
            self._reset_envs(done_ids)
        self._compute_observations()
        log = {f"Reward/{k}": float(v.mean()) for k, v in terms.items()}
        log["Reward/total_per_step"] = float(self._rew.mean())
        log["Episode/fall_rate"] = float(terminated.mean())
        extras = {"time_outs": torch.from_numpy(self._time_outs.copy()), "log": log}
        return (self.get_observations(), torch.from_numpy(self._rew.copy()),
                torch.from_numpy(self._dones.copy()), extras)

    def close(self) -> None:
        if self._rollout is not None:
            self._rollout.close()
            self._rollout = None

    # ------------------------------------------------------------------ physics

    def _physics_step(self, raw: np.ndarray) -> tuple[RewardState, dict, np.ndarray]:
        cfg = self.cfg
        self._prev_action[:] = self._action
        self._action[:] = clip_raw_action(raw, cfg.action)
        targets = action_to_joint_targets(self._action, cfg.action)
        ref_now = self.reference.lookup(self._cmd_idx, self._phase)
        if cfg.feedforward:
            tau = ref_now.tau_ff
            if cfg.velocity_feedforward:
                dq_ref = ref_now.dq_ref
                if cfg.stance_reference == "anchored":
                    dq_ref = np.where(np.repeat(ref_now.contact > 0.5, 3, axis=1), self._state[:, self._jv], dq_ref)
                tau = tau + self._velocity_gain * np.clip(dq_ref, -C.JOINT_VELOCITY_LIMIT, C.JOINT_VELOCITY_LIMIT)
            tau = np.clip(tau, -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
        else:
            tau = np.zeros_like(targets)
        if self.forces is not None:
            tau = self._apply_sustained_forces(tau, ref_now.contact)
        self.joint_targets[:] = targets
        self.applied_tau_ff[:] = tau
        self._control[:, :, :self.model.nu] = (targets + tau / cfg.kp)[:, None, :]
        self._prev_joint_vel[:] = self._state[:, self._jv]
        t_before = self._state[:, 0].copy()

        self._rollout.rollout(self._model_list, self._datas, self._state, self._control,
                              control_spec=self._control_spec, skip_checks=True, nstep=cfg.substeps,
                              state=self._out, sensordata=None, chunk_size=self._chunk_size)
        self._state[:] = self._out[:, -1]
        self._ep_len += 1
        self._phase += 1

        s = self._state
        quat = s[:, self._bq + 3:self._bq + 7]
        quat = quat / np.linalg.norm(quat, axis=1, keepdims=True)
        v_body = quat_rotate_inverse(quat, s[:, self._bv:self._bv + 3])
        self.last_base_lin_vel_body[:] = v_body
        self.last_base_ang_vel_body[:] = s[:, self._bv + 3:self._bv + 6]
        ref = self.reference.lookup(self._cmd_idx, self._phase)
        ref_q = self._stance_q_ref(ref, update_anchors=True)
        rs = RewardState(
            base_quat=quat, ref_roll_pitch=ref.roll_pitch,
            base_lin_vel=v_body, ref_lin_vel=ref.lin_vel_body,
            base_ang_vel=s[:, self._bv + 3:self._bv + 6], ref_ang_vel=ref.ang_vel_body,
            joint_pos=s[:, self._jq], ref_joint_pos=ref_q,
            action=self._action, previous_action=self._prev_action,
            joint_vel=s[:, self._jv], previous_joint_vel=self._prev_joint_vel, dt=cfg.policy_dt)
        total, terms = compute_rewards(rs, cfg.rewards)

        # Falls and diverged simulations (MuJoCo resets a diverged MjData: time restarts at 0).
        finite = np.all(np.isfinite(s), axis=1)
        diverged = ~finite | (np.abs(s[:, 0] - (t_before + cfg.policy_dt)) > 1e-6) | \
            (np.abs(s[:, self._qvel0:]).max(axis=1) > 1e3)
        height = s[:, self._bq + 2]
        gz = -1.0 + 2.0 * (quat[:, 1] ** 2 + quat[:, 2] ** 2)
        terminated = diverged | (height < cfg.min_base_height_m) | (gz > cfg.max_projected_gravity_z)
        total = np.where(finite, total, 0.0)
        self._rew[:] = total
        return rs, terms, terminated

    def _apply_sustained_forces(self, tau: np.ndarray, contact: np.ndarray) -> np.ndarray:
        """Put this step's sustained forces on the base (held over the substeps) and, with
        ``compensate`` and feed-forward, add their static compensation to ``tau``."""
        s = self._state
        quat = s[:, self._bq + 3:self._bq + 7]
        self.forces.update(self._ep_len)
        force = self.forces.world_forces(quat_yaw(quat))
        self.applied_base_force[:] = force
        self._control[:, :, self._base_force_col:self._base_force_col + 3] = force[:, None, :]
        if self.cfg.feedforward and self.cfg.randomization.sustained_force.compensate:
            dtau, _ = static_force_compensation(s[:, self._jq], quat_to_rotation_matrix(quat),
                                                contact > 0.5, force)
            tau = np.clip(tau + dtau, -C.TORQUE_LIMITS, C.TORQUE_LIMITS)
        return tau

    def _apply_pushes(self, alive: np.ndarray) -> None:
        r = self.cfg.randomization
        if r.max_push_vel <= 0 or self.common_step_counter % self._push_interval != 0:
            return
        ids = np.flatnonzero(alive)
        self._state[ids, self._bv:self._bv + 2] = self.rng.uniform(-r.max_push_vel, r.max_push_vel,
                                                                  size=(ids.size, 2))

    def _resample_commands(self, alive: np.ndarray) -> None:
        if self._fixed_cmd is not None:
            return
        due = alive & (self._ep_len % self._resample_interval == 0)
        ids = np.flatnonzero(due)
        if ids.size:
            self._cmd_idx[ids] = self.rng.integers(0, self.reference.num_commands, size=ids.size)

    def _reset_envs(self, ids: np.ndarray) -> None:
        cfg = self.cfg
        k = ids.size
        s = np.repeat(self._home[None, :], k, axis=0)
        q = C.DEFAULT_JOINT_POSITIONS + self.rng.uniform(-cfg.init_joint_noise_rad, cfg.init_joint_noise_rad,
                                                         size=(k, C.NUM_JOINTS))
        s[:, self._jq] = np.clip(q, C.JOINT_LOWER_LIMITS, C.JOINT_UPPER_LIMITS)
        s[:, self._bq + 2] += cfg.spawn_height_offset_m
        s[:, self._bv:self._bv + 6] = self.rng.uniform(-cfg.init_base_vel_noise, cfg.init_base_vel_noise,
                                                       size=(k, 6))
        s[:, 0] = 0.0
        self._state[ids] = s
        self._ep_len[ids] = 0
        self._phase[ids] = (self.rng.integers(0, self.reference.steps_per_cycle, size=k)
                            if cfg.random_initial_phase else 0)
        self._cmd_idx[ids] = (self._fixed_cmd if self._fixed_cmd is not None
                              else self.rng.integers(0, self.reference.num_commands, size=k))
        self._action[ids] = 0.0
        self._prev_action[ids] = 0.0
        self._prev_joint_vel[ids] = s[:, self._jv]
        if cfg.stance_reference == "anchored":
            # A reset robot's feet are its first anchors (the MPC's foot memory starts the same way).
            self._anchor[ids] = self._foot_positions_world(ids)
            self._anchor_contact[ids] = self.reference.lookup(self._cmd_idx[ids], self._phase[ids]).contact > 0.5

    def _foot_positions_world(self, ids: np.ndarray | slice = slice(None)) -> np.ndarray:
        """(B, 4, 3) foot-sphere centres of envs ``ids`` in the world frame, m."""
        s = self._state[ids]
        rot = quat_to_rotation_matrix(s[:, self._bq + 3:self._bq + 7])
        feet = leg_kinematics.foot_positions_base(s[:, self._jq])
        return s[:, None, self._bq:self._bq + 3] + np.einsum("nij,nlj->nli", rot, feet)

    def _stance_q_ref(self, ref, update_anchors: bool) -> np.ndarray:
        """The reference joint positions (N, 12) per ``EnvConfig.stance_reference``.  With
        ``update_anchors``, a foot whose reference contact starts now takes its present
        position as its anchor (the online CCMPC's touchdown memory)."""
        if self.cfg.stance_reference == "dataset":
            return ref.q_ref
        contact = ref.contact > 0.5
        if update_anchors:
            touchdown = contact & ~self._anchor_contact
            if touchdown.any():
                self._anchor[touchdown] = self._foot_positions_world()[touchdown]
            self._anchor_contact[:] = contact
        s = self._state
        rot = quat_to_rotation_matrix(s[:, self._bq + 3:self._bq + 7])
        rel = np.einsum("nji,nlj->nli", rot, self._anchor - s[:, None, self._bq:self._bq + 3])
        q_anchor = leg_kinematics.inverse_kinematics(rel, clamp=True)
        return np.where(np.repeat(contact, 3, axis=1), q_anchor, ref.q_ref)

    # ------------------------------------------------------------------ observations

    def _compute_observations(self) -> None:
        cfg = self.cfg
        s = self._state
        n = self.num_envs
        ang_vel = s[:, self._bv + 3:self._bv + 6]
        quat = s[:, self._bq + 3:self._bq + 7]
        q = s[:, self._jq]
        dq = s[:, self._jv]
        nz = cfg.noise
        if nz.enabled and nz.level > 0:
            u = lambda scale, m: self.rng.uniform(-1.0, 1.0, size=(n, m)) * (scale * nz.level)  # noqa: E731
            ang_vel = ang_vel + u(nz.ang_vel, 3)
            q = q + u(nz.joint_pos, C.NUM_JOINTS)
            dq = dq + u(nz.joint_vel, C.NUM_JOINTS)
        ref = self.reference.lookup(self._cmd_idx, self._phase)
        build_observation_batch(
            ang_vel, quat, self.reference.commands[self._cmd_idx], q, dq, self._action,
            self._stance_q_ref(ref, update_anchors=False),
            ref.contact, ref.phase_time_left, config=cfg.observation, out=self._obs)
        if nz.enabled and nz.level > 0 and nz.gravity > 0:
            # Gravity noise on the projected gravity itself (it is computed inside the builder).
            g = OBS_SLICES["projected_gravity"]
            self._obs[:, g] += (self.rng.uniform(-1.0, 1.0, size=(n, 3)) * (nz.gravity * nz.level
                                                                            * cfg.observation.gravity_scale))

    # ------------------------------------------------------------------ introspection (tests, tools)

    @property
    def command_index(self) -> np.ndarray:
        return self._cmd_idx

    @property
    def phase_step(self) -> np.ndarray:
        return self._phase

    @property
    def physics_state(self) -> np.ndarray:
        """(N, nstate) MuJoCo FULLPHYSICS states [time, qpos, qvel] (a view)."""
        return self._state

    def base_height(self) -> np.ndarray:
        return self._state[:, self._bq + 2].copy()

    def model_of(self, env: int) -> mujoco.MjModel:
        """The (randomised) model env ``env`` currently runs on."""
        return self._model_list[env]

    def friction_of(self, env: int) -> float:
        return float(self.pool_friction[self._model_idx[env]])

    def added_mass_of(self, env: int) -> float:
        return float(self.pool_added_mass[self._model_idx[env]])

    def joint_damping_of(self, env: int) -> float:
        """The leg joints' viscous damping of env ``env``'s model, N m s/rad."""
        return float(self.pool_joint_damping[self._model_idx[env]])

