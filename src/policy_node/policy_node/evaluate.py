"""Velocity tracking of an exported policy in its training environment (the sim-to-real table).

``evaluate_in_training_env`` runs ``episodes`` episodes of one policy as parallel
envs of one ``Go2TrackingEnv`` (the MuJoCo env it was trained in: training model,
LLC law inside position actuators, 0.005 s x 4 physics, the method's ``tau_ff``:
the dataset's for ``ours``, zero for the baselines) and measures how well the base
follows a fixed command.

Protocol (what differs from training, and why)
-----------------------------------------------
* Actions: the exported TorchScript actor (``policy_io.load_policy``), i.e. the
  mean action, no exploration noise.  Observation / action configs and physics
  step come from the policy's metadata.
* Command: ``command`` for every env from the reset on, never resampled (the
  full-stack tracking test holds one command); it must be a grid command of the
  dataset (0.5 m/s forward is).
* Pushes: off by default (the full-stack test has none); ``pushes=True`` uses the
  method's training pushes.
* Friction / added mass: ``randomize=False`` (default) runs every env on the
  nominal scene (ground friction ``scene.TerrainConfig().friction`` = 1.0, the
  bridge's default; no added mass), so this column differs from the full-stack
  column only by the stack, not by the ground.  ``randomize=True`` draws one
  friction in [0.5, 1.25] per episode (and, for Baseline-DR, an added base mass
  in [-1, 3] kg), as in training.
* Joint damping: the model's 2 N m s/rad without ``randomize`` (the bridge's default),
  the training range with it; ``joint_damping`` fixes it (e.g. 0.1, Unitree's model).
* LLC law and stance reference: the policy's own (metadata ``velocity_feedforward`` /
  ``stance_reference``), as it was trained.
* Observation noise: on, as in training (``obs_noise=False`` turns it off).  The
  real stack feeds the policy sensor data and estimates, which are not clean either.
* Reset: as in training (joint noise +-0.1 rad, small base velocity, a 2 cm drop,
  random gait phase).
* Episode: ``duration_s`` (20 s = 1000 policy steps) or until the env's own fall
  test (base height < 0.18 m, tilt > ~45 deg, diverged simulation).

Metric
------
The true base velocity in the body frame after every policy step (sample times
``k * 0.02 s``, k = 1..T; ``Go2TrackingEnv.last_base_lin_vel_body`` /
``last_base_ang_vel_body``).  Per episode and axis,
``rmse = sqrt(mean((v - v_cmd)^2))`` over the samples with ``t >= skip_s``
(1.0 s, as the bringup summary skips 1 s after the locomotion start) and before
the fall (the step that detects the fall is excluded, as the summary's
``t < fall_time``).  vx, vy in m/s (body x, y); wz in rad/s (body z).  An
episode that falls before ``skip_s`` has no sample: its RMSE is NaN and the
means skip it (``fell`` counts it).  ``mean_std`` gives the mean and the sample
standard deviation (ddof = 1) over the episodes with a figure.
"""

from __future__ import annotations

import dataclasses
import math
import time
from pathlib import Path

import numpy as np
import torch

from go2_common import scene
from policy_node.env import METHODS, EnvConfig, Go2TrackingEnv, ObservationNoiseConfig, RandomizationConfig
from policy_node.policy_io import load_policy
from policy_node.train import DEFAULT_DATASET, load_reference

AXES = ("vx", "vy", "wz")


def masked_rmse(error: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """RMS of ``error`` over the True entries of ``mask``, per column.

    Args:
        error: (T, E) errors (any unit).
        mask: (T, E) bool, samples that count.
    Returns:
        (E,) RMSE per column; NaN where a column has no sample.
    """
    error = np.asarray(error, dtype=np.float64)
    mask = np.asarray(mask, dtype=bool)
    n = mask.sum(axis=0)
    sq = np.where(mask, error, 0.0) ** 2
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(n > 0, np.sqrt(sq.sum(axis=0) / np.maximum(n, 1)), np.nan)


def mean_std(values) -> tuple[float, float]:
    """(mean, sample std with ddof 1) of the finite values; std 0 for one value, NaN for none."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std(ddof=1)) if v.size > 1 else 0.0


@dataclasses.dataclass
class EvaluationResult:
    """Per-episode figures, shapes (E,); see the module docstring for the protocol."""

    method: str
    policy_path: str
    command: tuple[float, float, float]  #: (vx m/s, vy m/s, wz rad/s)
    duration_s: float
    skip_s: float
    seed: int
    randomize: bool
    pushes: bool
    obs_noise: bool
    rmse_vx: np.ndarray  #: m/s
    rmse_vy: np.ndarray  #: m/s
    rmse_wz: np.ndarray  #: rad/s
    fell: np.ndarray  #: bool
    fall_time_s: np.ndarray  #: sim time of the fall, s (NaN: none)
    friction: np.ndarray  #: ground friction of each episode
    added_mass_kg: np.ndarray
    joint_damping: np.ndarray  #: leg joints' viscous damping of each episode, N m s/rad
    wall_s: float

    @property
    def episodes(self) -> int:
        return int(self.fell.size)

    def summary(self) -> dict:
        """Mean and std (ddof 1) per axis, the fall count and rate."""
        out = {}
        for ax in AXES:
            m, s = mean_std(getattr(self, f"rmse_{ax}"))
            out[f"rmse_{ax}_mean"], out[f"rmse_{ax}_std"] = m, s
        out["falls"] = int(self.fell.sum())
        out["fall_rate"] = float(self.fell.mean()) if self.fell.size else math.nan
        return out

    def to_dict(self) -> dict:
        """JSON-ready (NaN becomes None)."""
        clean = lambda a: [None if isinstance(x, float) and not math.isfinite(x) else x  # noqa: E731
                           for x in np.asarray(a).tolist()]
        d = {k: getattr(self, k) for k in ("method", "policy_path", "duration_s", "skip_s", "seed",
                                           "randomize", "pushes", "obs_noise", "wall_s")}
        d["command"] = list(self.command)
        d["episodes"] = self.episodes
        d.update({k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                  for k, v in self.summary().items()})
        d["per_episode"] = {k: clean(getattr(self, k)) for k in
                            ("rmse_vx", "rmse_vy", "rmse_wz", "fell", "fall_time_s", "friction", "added_mass_kg",
                             "joint_damping")}
        return d


def evaluate_in_training_env(policy_path: str | Path, method: str, *, episodes: int = 10,
                             command: tuple[float, float, float] = (0.5, 0.0, 0.0),
                             duration_s: float = 20.0, skip_s: float = 1.0, seed: int = 0,
                             dataset: str = str(DEFAULT_DATASET), randomize: bool = False,
                             pushes: bool = False, obs_noise: bool = True, nthread: int = 2,
                             joint_damping: float | None = None, progress=None) -> EvaluationResult:
    """Evaluate one exported policy (see the module docstring).

    Args:
        policy_path: ``policy.pt`` exported by ``train.py``.
        method: "ours" (dataset tau_ff) or "baseline" / "baseline_dr" (tau_ff = 0).
        episodes: parallel envs, one episode each.
        dataset: reference dataset file, or "synthetic" (tests).
        joint_damping: the leg joints' viscous damping, N m s/rad, in every env (the
            LLC's compensation matched, as in training); None: the model's 2, or with
            ``randomize`` the training range.
        progress: optional callable ``f(steps_done)`` called after each policy step.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if episodes < 1 or duration_s <= 0:
        raise ValueError("episodes must be >= 1 and duration_s > 0")
    t0 = time.monotonic()
    policy = load_policy(policy_path)
    if policy.meta.get("method", method) != method:
        raise ValueError(f"{policy_path} was trained as {policy.meta['method']!r}, not {method!r}")
    physics_dt = float(policy.meta.get("physics_dt", 0.005))
    substeps = int(policy.meta.get("substeps", 4))
    rand = RandomizationConfig() if randomize else RandomizationConfig(
        friction_range=(scene.TerrainConfig().friction,) * 2, added_mass_range=(0.0, 0.0))
    if not pushes:
        rand.max_push_vel = 0.0
    if joint_damping is not None:
        rand.joint_damping_range = (float(joint_damping),) * 2
    elif not randomize:
        rand.joint_damping_range = None
    dt = physics_dt * substeps
    steps = int(round(duration_s / dt))
    cfg = EnvConfig(method=method, num_envs=episodes, seed=seed, physics_dt=physics_dt, substeps=substeps,
                    nthread=nthread, num_models=episodes, fixed_command=tuple(map(float, command)),
                    # Longer than the run, so no time-out reset happens inside it.
                    episode_length_s=(steps + 10) * dt,
                    randomization=rand, noise=ObservationNoiseConfig(enabled=obs_noise),
                    observation=policy.observation, action=policy.action,
                    # The LLC law and reference the policy was trained with (its metadata).
                    velocity_feedforward=bool(policy.meta.get("velocity_feedforward", False)),
                    stance_reference=policy.meta.get("stance_reference", "dataset"))
    env = Go2TrackingEnv(cfg, load_reference(dataset))
    try:
        lin = np.zeros((steps, episodes, 3))
        ang = np.zeros((steps, episodes, 3))
        valid = np.zeros((steps, episodes), dtype=bool)
        alive = np.ones(episodes, dtype=bool)
        fall_t = np.full(episodes, np.nan)
        obs = env.get_observations()["policy"].numpy()
        for k in range(steps):
            actions = policy(obs)
            o, _, done, _ = env.step(torch.from_numpy(actions).float())
            obs = o["policy"].numpy()
            done = done.numpy().astype(bool)
            lin[k], ang[k] = env.last_base_lin_vel_body, env.last_base_ang_vel_body
            fell_now = alive & done
            fall_t[fell_now] = (k + 1) * dt
            alive &= ~done
            valid[k] = alive
            if progress is not None:
                progress(k + 1)
            if not alive.any():
                break
        t = (np.arange(steps) + 1) * dt
        valid &= (t >= skip_s - 1e-9)[:, None]
        cmd = np.asarray(command, dtype=np.float64)
        rmse = (masked_rmse(lin[..., 0] - cmd[0], valid), masked_rmse(lin[..., 1] - cmd[1], valid),
                masked_rmse(ang[..., 2] - cmd[2], valid))
        friction = np.array([env.friction_of(i) for i in range(episodes)])
        added = np.array([env.added_mass_of(i) for i in range(episodes)])
        damping = np.array([env.joint_damping_of(i) for i in range(episodes)])
    finally:
        env.close()
    return EvaluationResult(method=method, policy_path=str(policy_path), command=tuple(map(float, command)),
                            duration_s=steps * dt, skip_s=skip_s, seed=seed, randomize=randomize,
                            pushes=pushes, obs_noise=obs_noise, rmse_vx=rmse[0], rmse_vy=rmse[1],
                            rmse_wz=rmse[2], fell=~np.isnan(fall_t), fall_time_s=fall_t,
                            friction=friction, added_mass_kg=added, joint_damping=damping, wall_s=time.monotonic() - t0)
