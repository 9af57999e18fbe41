"""PPO training of the motion-tracking policy with rsl-rl-lib (the framework of the paper).

``train(TrainConfig(...))`` builds the environment (``env.py``) and rsl-rl-lib's
``OnPolicyRunner``, runs the iterations and exports the final actor.  Output
folder (default ``runs/train/<method>/``)::

    config.json          the TrainConfig (with the env and PPO configs) of the run
    progress.csv         one row per iteration (reward, env steps, wall time, losses, ...)
    events.out.tfevents.* TensorBoard scalars (rsl-rl-lib's logger)
    model_<it>.pt        checkpoints every ``save_interval`` iterations and at the end
    policy.pt            the exported TorchScript actor (``policy_io``)
    MODEL_CARD.md        method, iterations, env steps, wall time, final reward, dataset, seed

``resume=True`` continues from the newest ``model_<it>.pt`` of the folder (actor,
critic, optimizer, learning rate) up to ``iterations`` in total; the CSV and the
cumulative env steps / wall time go on where they stopped.  Ctrl-C saves a
checkpoint of the last finished iteration first.  With ``install=True`` a
completed run copies ``policy.pt`` and ``MODEL_CARD.md`` to
``src/policy_node/policies/<method>/`` for the node.

Hyperparameters: legged_gym's PPO defaults (``PPOConfig``): actor and critic MLPs
[512, 256, 128] ELU, initial action std 1, lr 1e-3 with the adaptive (KL 0.01)
schedule, gamma 0.99, lambda 0.95, 24 steps per env, 5 epochs x 4 mini-batches,
clip 0.2, entropy 0.01, value loss coef 1 (clipped), max grad norm 1; no
observation normalisation (the observation has fixed scales).  The critic sees
the actor's observation (the paper: no privileged information).
"""

from __future__ import annotations

import contextlib
import csv
import dataclasses
import io
import json
import math
import os
import re
import shutil
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import torch

from policy_node.env import METHODS, EnvConfig, Go2TrackingEnv
from policy_node.policy_io import export_policy, policy_meta
from policy_node.reference import ReferenceTable, dataset_fingerprint, synthetic_reference_arrays
from policy_node.convergence import PLATEAU_TOLERANCE, PLATEAU_WINDOW, reward_plateau

#: Repository root (src/policy_node/policy_node/train.py -> 3 levels up), or $GO2_REPO_ROOT.
REPO_ROOT = Path(os.environ.get("GO2_REPO_ROOT", Path(__file__).resolve().parents[3]))
DEFAULT_DATASET = REPO_ROOT / "data" / "reference_dataset.npz"
POLICIES_DIR = REPO_ROOT / "src" / "policy_node" / "policies"

CSV_FIELDS = ("iteration", "env_steps", "wall_time_s", "mean_reward", "mean_episode_length",
              "mean_step_reward", "fall_rate", "steps_per_s", "collection_time_s", "learning_time_s",
              "learning_rate", "action_std", "value_loss", "surrogate_loss", "entropy")


def repo_relative(path: str | Path) -> str:
    """``path`` relative to the repository root where it lies inside it (model cards
    must not name a machine's absolute paths); other paths and "synthetic" unchanged."""
    if str(path) == "synthetic":
        return "synthetic"
    resolved = Path(path).resolve()
    try:
        return resolved.relative_to(REPO_ROOT.resolve()).as_posix()
    except ValueError:
        return str(path)


@dataclasses.dataclass
class PPOConfig:
    """legged_gym's PPO / runner defaults (see the module docstring)."""

    num_steps_per_env: int = 24
    save_interval: int = 50
    hidden_dims: tuple[int, ...] = (512, 256, 128)
    activation: str = "elu"
    init_noise_std: float = 1.0
    value_loss_coef: float = 1.0
    use_clipped_value_loss: bool = True
    clip_param: float = 0.2
    entropy_coef: float = 0.01
    num_learning_epochs: int = 5
    num_mini_batches: int = 4
    learning_rate: float = 1e-3
    schedule: str = "adaptive"
    gamma: float = 0.99
    lam: float = 0.95
    desired_kl: float = 0.01
    max_grad_norm: float = 1.0
    #: legged_gym starts every env at a random point of its episode (decorrelates resets).
    init_at_random_ep_len: bool = True


@dataclasses.dataclass
class TrainConfig:
    method: str = "ours"
    #: 512 envs x 24 steps x 800 iterations (~9.8 M steps) fit ~40 min on the 2-core machine.
    iterations: int = 800
    num_envs: int = 512
    seed: int = 0
    out_dir: str = ""  # default runs/train/<method>
    #: Reference dataset file, or "synthetic" (tests / benchmarks only).
    dataset: str = str(DEFAULT_DATASET)
    torch_threads: int = 2
    #: Keep only the newest this many ``model_<it>.pt`` files in ``out_dir`` (0: all), so
    #: a long run's folder stays small enough to commit between sessions.
    keep_checkpoints: int = 0
    ppo: PPOConfig = dataclasses.field(default_factory=PPOConfig)
    env: EnvConfig | None = None  # default: EnvConfig(method, num_envs, seed)

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"method must be one of {METHODS}, got {self.method!r}")
        if self.iterations < 1:
            raise ValueError("iterations must be >= 1")
        if not self.out_dir:
            self.out_dir = str(REPO_ROOT / "runs" / "train" / self.method)
        if self.env is None:
            self.env = EnvConfig(method=self.method, num_envs=self.num_envs, seed=self.seed)
        if self.env.method != self.method or self.env.num_envs != self.num_envs:
            raise ValueError("env.method / env.num_envs disagree with method / num_envs")


@dataclasses.dataclass
class TrainResult:
    out_dir: Path
    policy_path: Path | None
    iterations: int  #: iterations done in total (all sessions)
    env_steps: int
    wall_time_s: float
    final_mean_reward: float
    completed: bool
    installed_to: Path | None = None
    rows: list[dict] = dataclasses.field(default_factory=list)


def rsl_rl_train_cfg(ppo: PPOConfig) -> dict[str, Any]:
    """The runner configuration dict of rsl-rl-lib 5.x."""
    return {
        "num_steps_per_env": ppo.num_steps_per_env,
        "save_interval": ppo.save_interval,
        "obs_groups": {"actor": ["policy"], "critic": ["policy"]},
        "logger": "tensorboard",
        "check_for_nan": True,
        "algorithm": {
            "class_name": "PPO",
            "value_loss_coef": ppo.value_loss_coef,
            "use_clipped_value_loss": ppo.use_clipped_value_loss,
            "clip_param": ppo.clip_param,
            "entropy_coef": ppo.entropy_coef,
            "num_learning_epochs": ppo.num_learning_epochs,
            "num_mini_batches": ppo.num_mini_batches,
            "learning_rate": ppo.learning_rate,
            "schedule": ppo.schedule,
            "gamma": ppo.gamma,
            "lam": ppo.lam,
            "desired_kl": ppo.desired_kl,
            "max_grad_norm": ppo.max_grad_norm,
        },
        "actor": {
            "class_name": "MLPModel",
            "hidden_dims": list(ppo.hidden_dims),
            "activation": ppo.activation,
            "obs_normalization": False,
            "distribution_cfg": {"class_name": "GaussianDistribution", "init_std": ppo.init_noise_std,
                                 "std_type": "scalar"},
        },
        "critic": {
            "class_name": "MLPModel",
            "hidden_dims": list(ppo.hidden_dims),
            "activation": ppo.activation,
            "obs_normalization": False,
        },
    }


def load_reference(dataset: str) -> ReferenceTable:
    if dataset == "synthetic":
        return ReferenceTable.from_arrays(synthetic_reference_arrays())
    path = Path(dataset)
    if not path.is_file():
        raise FileNotFoundError(f"reference dataset {path} not found: generate it with "
                                "`python3 scripts/make_reference_dataset.py`")
    return ReferenceTable.load(path)


def make_runner(env: Go2TrackingEnv, ppo: PPOConfig, log_dir: str | None, quiet: bool = True):
    from rsl_rl.runners import OnPolicyRunner  # noqa: PLC0415

    with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
        runner = OnPolicyRunner(env, rsl_rl_train_cfg(ppo), log_dir=log_dir, device="cpu")
    # rsl-rl-lib stores `git status` / `git diff` of its own repository with each run; the
    # venv lies inside this repository, so that would run git on it: not wanted here.
    runner.logger.git_status_repos = []
    return runner


def latest_checkpoint(out_dir: Path) -> tuple[Path, int] | None:
    best = None
    for p in Path(out_dir).glob("model_*.pt"):
        m = re.fullmatch(r"model_(\d+)\.pt", p.name)
        if m and (best is None or int(m.group(1)) > best[1]):
            best = (p, int(m.group(1)))
    return best


def prune_checkpoints(out_dir: Path, keep: int) -> list[Path]:
    """Delete all but the newest ``keep`` ``model_<it>.pt`` of ``out_dir``; returns the deleted."""
    found = sorted((int(m.group(1)), p) for p in Path(out_dir).glob("model_*.pt")
                   if (m := re.fullmatch(r"model_(\d+)\.pt", p.name)))
    doomed = [p for _, p in found[:-keep]] if keep > 0 else []
    for p in doomed:
        p.unlink(missing_ok=True)
    return doomed


def _read_rows(path: Path, up_to_iteration: int) -> list[dict]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [r for r in csv.DictReader(f) if int(r["iteration"]) <= up_to_iteration]


def _write_rows(path: Path, rows: list[dict]) -> None:
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def _config_dict(cfg: TrainConfig) -> dict:
    return json.loads(json.dumps(dataclasses.asdict(cfg), default=str))


#: Settings a resumed run must share with the run it continues (they change what is learned),
#: unless the resume names them in ``accept_changes``.
RESUME_MUST_MATCH = ("method", "env.stance_reference", "env.velocity_feedforward",
                     "env.randomization.sustained_force", "env.randomization.joint_damping_range",
                     "env.observation", "env.action", "env.rewards", "ppo.hidden_dims", "ppo.activation")
#: Settings added after runs had started, with the value those runs trained with (a stored
#: ``config.json`` that lacks the key ran with this, not with today's default).
LEGACY_VALUES = {"env.randomization.joint_damping_range": None}


def _get(tree: dict, dotted: str):
    for key in dotted.split("."):
        if not isinstance(tree, dict) or key not in tree:
            return None
        tree = tree[key]
    return tree


def _check_resume_config(path: Path, cfg: TrainConfig, start: int,
                         accept_changes: tuple[str, ...] = ()) -> list[dict]:
    """Compare a resumed run's settings with its stored ``config.json``.

    Returns the run's record of changes: the stored ``changes`` plus one entry
    ``{"iteration", "key", "from", "to"}`` per ``RESUME_MUST_MATCH`` setting that differs
    and is named in ``accept_changes`` (a deliberate change of curriculum, e.g. joint
    damping randomised from a given iteration on).  Raises ``ValueError`` for a differing
    setting not named there: a resume with a forgotten option would silently train another
    policy.  Settings the stored file lacks take their ``LEGACY_VALUES`` or defaults."""
    unknown = [k for k in accept_changes if k not in RESUME_MUST_MATCH]
    if unknown:
        raise ValueError(f"accept_changes names {unknown}, which are not resume-checked settings "
                         f"({', '.join(RESUME_MUST_MATCH)})")
    if not path.is_file():
        return []
    stored = json.loads(path.read_text())
    fresh = _config_dict(cfg)
    defaults = _config_dict(TrainConfig(method=cfg.method))
    changes = list(stored.get("changes", []))
    differ = []
    for key in RESUME_MUST_MATCH:
        old = _get(stored, key)
        if old is None:
            old = LEGACY_VALUES[key] if key in LEGACY_VALUES else _get(defaults, key)
        new = _get(fresh, key)
        if old == new:
            continue
        if key in accept_changes:
            changes.append({"iteration": start, "key": key, "from": old, "to": new})
        else:
            differ.append(f"{key}: run {old!r}, now {new!r}")
    if differ:
        raise ValueError(f"--resume of {path.parent} with other settings than the run's ("
                         + "; ".join(differ) + "): pass the run's options, train into a new --out, "
                         "or accept the change on purpose (--accept-change KEY)")
    return changes


def train(cfg: TrainConfig, resume: bool = False, progress: bool = True, install: bool = True,
          quiet: bool = True, accept_changes: tuple[str, ...] = ()) -> TrainResult:
    """Train (or resume) one policy; see the module docstring.

    ``accept_changes``: ``RESUME_MUST_MATCH`` settings a resume may change on purpose; the
    change is recorded in ``config.json`` (``changes``) and on the model card."""
    out = Path(cfg.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(max(1, cfg.torch_threads))
    ckpt = latest_checkpoint(out) if resume else None
    if resume and ckpt is None:
        print(f"[train] nothing to resume in {out}: starting from scratch", file=sys.stderr)
    start = ckpt[1] + 1 if ckpt else 0
    changes = _check_resume_config(out / "config.json", cfg, start, tuple(accept_changes)) if ckpt else []
    # A resumed session gets its own seed offset (new episodes, not a replay of the first ones).
    torch.manual_seed(cfg.seed + start)
    env_cfg = dataclasses.replace(cfg.env, seed=cfg.seed + start)
    reference = load_reference(cfg.dataset)
    dataset_sha = dataset_fingerprint(None if cfg.dataset == "synthetic" else cfg.dataset)
    (out / "config.json").write_text(json.dumps(
        {**_config_dict(cfg), "dataset_sha256": dataset_sha, "resumed_at": start, "changes": changes}, indent=2))

    env = Go2TrackingEnv(env_cfg, reference)
    runner = make_runner(env, cfg.ppo, str(out), quiet=quiet)
    csv_path = out / "progress.csv"
    rows: list[dict] = []
    if ckpt is not None:
        runner.load(str(ckpt[0]))
        runner.current_learning_iteration = start
        rows = _read_rows(csv_path, ckpt[1])
    env_steps = int(rows[-1]["env_steps"]) if rows else 0
    wall = float(rows[-1]["wall_time_s"]) if rows else 0.0
    steps_per_iter = cfg.ppo.num_steps_per_env * cfg.num_envs
    settle_iterations = math.ceil(env_cfg.max_episode_length / cfg.ppo.num_steps_per_env)
    state = {"completed": ckpt[1] if ckpt else None, "env_steps": env_steps, "wall": wall,
             "t_last": time.monotonic()}

    bar = None
    if progress:
        from tqdm import tqdm  # noqa: PLC0415

        bar = tqdm(total=cfg.iterations, initial=start, unit="it", dynamic_ncols=True,
                   desc=f"{cfg.method}", file=sys.stderr)

    # rsl-rl-lib (pinned to 5.5.1 in requirements/base.lock) has no per-iteration callback:
    # its Logger.log(**locals of learn()) is wrapped to write progress.csv and the bar,
    # reading Logger.ep_extras / rewbuffer / lenbuffer before and after it runs.
    # tests/unit/policy_node/test_train.py checks that these members exist.
    logger = runner.logger
    original_log = logger.log

    def log_hook(**kw):
        extras = list(logger.ep_extras)
        with contextlib.redirect_stdout(io.StringIO()):
            original_log(**kw)
        now = time.monotonic()
        state["wall"] += now - state["t_last"]
        state["t_last"] = now
        state["env_steps"] += steps_per_iter
        state["completed"] = kw["it"]
        step_rew = [float(e["Reward/total_per_step"]) for e in extras if "Reward/total_per_step" in e]
        falls = [float(e["Episode/fall_rate"]) for e in extras if "Episode/fall_rate" in e]
        iter_time = kw["collect_time"] + kw["learn_time"]
        loss = kw["loss_dict"]
        # After a resume the episode buffers start empty, and for one episode length they
        # hold only the episodes that ended early (falls, the randomly shortened first ones):
        # their mean reads as a dip that training never had, so it is not reported.
        settled = start == 0 or kw["it"] - start >= settle_iterations
        # The first iteration after a resume collects from every env reset at once (the
        # start transients of a whole batch): its reward per step read half the value of
        # the iterations around it (0.0154 against 0.029, baseline at 451), so it is not
        # reported either.
        first_after_resume = start > 0 and kw["it"] == start
        row = {
            "iteration": kw["it"],
            "env_steps": state["env_steps"],
            "wall_time_s": round(state["wall"], 3),
            "mean_reward": statistics.mean(logger.rewbuffer) if logger.rewbuffer and settled else math.nan,
            "mean_episode_length": statistics.mean(logger.lenbuffer) if logger.lenbuffer and settled else math.nan,
            "mean_step_reward": statistics.mean(step_rew) if step_rew and not first_after_resume else math.nan,
            "fall_rate": statistics.mean(falls) if falls else math.nan,
            "steps_per_s": round(steps_per_iter / iter_time, 1) if iter_time > 0 else math.nan,
            "collection_time_s": round(kw["collect_time"], 4),
            "learning_time_s": round(kw["learn_time"], 4),
            "learning_rate": kw["learning_rate"],
            "action_std": float(kw["action_std"].detach().mean()),
            "value_loss": loss.get("value", math.nan),
            "surrogate_loss": loss.get("surrogate", math.nan),
            "entropy": loss.get("entropy", math.nan),
        }
        rows.append(row)
        _write_rows(csv_path, rows)
        if cfg.keep_checkpoints > 0:
            prune_checkpoints(out, cfg.keep_checkpoints)
        if bar is not None:
            bar.update(1)
            bar.set_postfix(reward=f"{row['mean_reward']:.2f}", step_rew=f"{row['mean_step_reward']:.4f}",
                            sps=f"{row['steps_per_s']:.0f}", refresh=False)

    logger.log = log_hook
    remaining = cfg.iterations - start
    completed_run = False
    try:
        if remaining > 0:
            # On a resume too (legged_gym's reason: time-outs spread over the iterations).
            runner.learn(remaining, init_at_random_ep_len=cfg.ppo.init_at_random_ep_len)
        completed_run = True
    except KeyboardInterrupt:
        done = state["completed"]
        if done is not None:
            runner.current_learning_iteration = done
            runner.save(str(out / f"model_{done}.pt"))
            print(f"\n[train] interrupted: saved {out / f'model_{done}.pt'}; rerun with --resume",
                  file=sys.stderr)
        else:
            print("\n[train] interrupted before the first iteration finished", file=sys.stderr)
    finally:
        if bar is not None:
            bar.close()
        env.close()
        if cfg.keep_checkpoints > 0:  # the run's own final / interrupt save comes after the last log
            prune_checkpoints(out, cfg.keep_checkpoints)

    total_iters = (state["completed"] + 1) if state["completed"] is not None else 0
    final_reward = float(rows[-1]["mean_reward"]) if rows else math.nan
    result = TrainResult(out_dir=out, policy_path=None, iterations=total_iters,
                         env_steps=state["env_steps"], wall_time_s=state["wall"],
                         final_mean_reward=final_reward, completed=completed_run, rows=rows)
    if not completed_run:
        return result
    meta = policy_meta(cfg.method, env_cfg.observation, env_cfg.action, reference.command_range,
                       iterations=total_iters, env_steps=state["env_steps"],
                       wall_time_s=round(state["wall"], 1), final_mean_reward=final_reward,
                       dataset=repo_relative(cfg.dataset), dataset_sha256=dataset_sha, seed=cfg.seed,
                       num_envs=cfg.num_envs, physics_dt=env_cfg.physics_dt, substeps=env_cfg.substeps,
                       velocity_feedforward=env_cfg.velocity_feedforward,
                       stance_reference=env_cfg.stance_reference,
                       joint_damping_range=env_cfg.randomization.joint_damping_range, training_changes=changes)
    result.policy_path = export_policy(runner.alg.get_policy(), out / "policy.pt", meta)
    (out / "MODEL_CARD.md").write_text(model_card(meta, rows))
    if install:
        dest = POLICIES_DIR / cfg.method
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy2(result.policy_path, dest / "policy.pt")
        shutil.copy2(out / "MODEL_CARD.md", dest / "MODEL_CARD.md")
        # The learning curve travels with the policy (runs/ is not committed).
        shutil.copy2(csv_path, dest / "progress.csv")
        result.installed_to = dest
    return result


class CheckpointError(RuntimeError):
    """A run folder or checkpoint that cannot be exported (missing file, foreign layout)."""


def export_checkpoint(run_dir: str | Path, out_path: str | Path, checkpoint: str | Path | None = None) -> Path:
    """Export a checkpoint of a (possibly unfinished) training run as a ``policy.pt``.

    ``run_dir`` holds the run's ``config.json``, ``progress.csv`` and ``model_<it>.pt``;
    ``checkpoint`` defaults to its newest.  The actor is rebuilt with the run's hidden
    sizes and activation, and the metadata (observation / action scales, command range,
    iterations, env steps, wall time, dataset) is that of the run at the checkpoint's
    iteration, so ``load_policy`` and the policy node treat it like a finished run's
    export (``interim: true`` marks it).  No environment is built.  Returns ``out_path``.
    """
    from policy_node.action import ActionConfig  # noqa: PLC0415
    from policy_node.observation import ObservationConfig  # noqa: PLC0415
    from policy_node.policy_io import make_actor  # noqa: PLC0415

    run_dir = Path(run_dir)
    config_path = run_dir / "config.json"
    if not config_path.is_file():
        raise CheckpointError(f"{run_dir} has no config.json: not a train_policy.py output folder")
    if checkpoint is None:
        found = latest_checkpoint(run_dir)
        if found is None:
            raise CheckpointError(f"{run_dir} has no model_<it>.pt checkpoint")
        checkpoint = found[0]
    checkpoint = Path(checkpoint)
    if not checkpoint.is_file():
        raise CheckpointError(f"checkpoint {checkpoint} not found")
    cfg = json.loads(config_path.read_text())
    state = torch.load(checkpoint, map_location="cpu", weights_only=False)
    if not isinstance(state, dict) or "actor_state_dict" not in state or "iter" not in state:
        raise CheckpointError(f"{checkpoint} is not an rsl-rl-lib checkpoint (no actor_state_dict / iter)")
    iteration = int(state["iter"])
    ppo, env = cfg["ppo"], cfg["env"]
    actor = make_actor(hidden_dims=tuple(ppo["hidden_dims"]), activation=ppo["activation"])
    actor.load_state_dict(state["actor_state_dict"])
    rows = _read_rows(run_dir / "progress.csv", iteration)
    last = rows[-1] if rows else {}
    observation = ObservationConfig(**{k: tuple(v) if isinstance(v, list) else v
                                       for k, v in env["observation"].items()})
    action = ActionConfig(**env["action"])
    reference = load_reference(cfg["dataset"])
    meta = policy_meta(cfg["method"], observation, action, reference.command_range,
                       iterations=iteration + 1, env_steps=int(last.get("env_steps", 0)),
                       wall_time_s=round(float(last.get("wall_time_s", 0.0)), 1),
                       final_mean_reward=float(last.get("mean_reward", math.nan)),
                       dataset=repo_relative(cfg["dataset"]), dataset_sha256=cfg.get("dataset_sha256", ""),
                       seed=cfg["seed"], num_envs=cfg["num_envs"], physics_dt=env["physics_dt"],
                       substeps=env["substeps"], interim=True, checkpoint=repo_relative(checkpoint),
                       velocity_feedforward=bool(env.get("velocity_feedforward", False)),
                       stance_reference=env.get("stance_reference", "dataset"),
                       joint_damping_range=env["randomization"].get(
                           "joint_damping_range", LEGACY_VALUES["env.randomization.joint_damping_range"]),
                       training_changes=[c for c in cfg.get("changes", []) if c["iteration"] <= iteration])
    return export_policy(actor, out_path, meta)


def _last_reported(rows: list[dict], key: str):
    """The newest finite value of ``key`` in the progress rows (the iterations just after
    a resume report none), or None."""
    for row in reversed(rows):
        value = row.get(key)
        try:
            if value not in (None, "") and math.isfinite(float(value)):
                return value
        except (TypeError, ValueError):
            continue
    return None


def _damping_text(damping_range) -> str:
    if damping_range is None:
        return "the model's (2 N m s/rad)"
    lo, hi = damping_range
    return f"{lo:g} N m s/rad" if lo == hi else f"uniform in [{lo:g}, {hi:g}] N m s/rad per model copy"


def _changes_text(changes: list[dict]) -> str:
    if not changes:
        return "none"
    return "; ".join(f"from iteration {c['iteration']}: `{c['key']}` {c['from']!r} -> {c['to']!r}" for c in changes)


def model_card(meta: dict, rows: list[dict]) -> str:
    """MODEL_CARD.md of an exported policy."""
    last = rows[-1] if rows else {}
    plateau = reward_plateau(rows)
    converged = ("n/a" if plateau is None else
                 f"{plateau:+.1%} ({'flat' if abs(plateau) < PLATEAU_TOLERANCE else 'still changing'}: "
                 f"< {PLATEAU_TOLERANCE:.0%} counts as flat)")
    fmt = lambda v, spec: format(float(v), spec) if v not in (None, "") and not math.isnan(float(v)) else "n/a"  # noqa: E731
    return f"""# Go2 motion-tracking policy: `{meta['method']}`

| field | value |
| --- | --- |
| method | {meta['method']} ({'policy + CCMPC feed-forward torque' if meta['method'] == 'ours' else 'policy only, tau_ff = 0'}{', extra domain randomisation' if meta['method'] == 'baseline_dr' else ''}) |
| iterations | {meta['iterations']} |
| env steps | {meta['env_steps']:,} |
| envs | {meta['num_envs']} |
| wall time | {meta['wall_time_s']:.0f} s ({meta['wall_time_s'] / 60:.1f} min) |
| final mean episode reward | {fmt(meta['final_mean_reward'], '.3f')} |
| final mean episode length | {fmt(_last_reported(rows, 'mean_episode_length'), '.1f')} steps |
| final mean reward per step | {fmt(_last_reported(rows, 'mean_step_reward'), '.5f')} |
| reward change over the last {PLATEAU_WINDOW:.0%} of iterations | {converged} |
| joint damping | {_damping_text(meta.get('joint_damping_range'))} |
| changes during training | {_changes_text(meta.get('training_changes') or [])} |
| dataset | `{meta['dataset']}` |
| dataset sha256 | `{meta['dataset_sha256']}` |
| seed | {meta['seed']} |
| physics | {meta['physics_dt']} s x {meta['substeps']} per 0.02 s policy step, Kp {meta['kp']}, Kd {meta['kd']} |
| observation | 65 (policy_node/observation.py), scales {meta['observation']} |
| action | a = q_default + {meta['action']['action_scale']} * clip(raw, +-{meta['action']['clip_actions']}), clipped to the joint range |

Trained with `scripts/train_policy.py` (rsl-rl-lib PPO, legged_gym hyperparameters; see
`policy_node/train.py`).  Load with `policy_node.policy_io.load_policy`.
"""
