"""Training smoke test: 2 PPO iterations on 8 envs, checkpoint, resume, TorchScript export."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
import torch

from policy_node.env import EnvConfig
from policy_node.policy_io import PolicyLoadError, export_policy, load_policy, make_actor, policy_meta
from policy_node.train import PPOConfig, TrainConfig, latest_checkpoint, make_runner, rsl_rl_train_cfg, train


def _cfg(tmp_path, iterations):
    ppo = PPOConfig(num_steps_per_env=4, save_interval=1, num_mini_batches=2)
    return TrainConfig(method="ours", iterations=iterations, num_envs=8, seed=3, out_dir=str(tmp_path / "run"),
                       dataset="synthetic", ppo=ppo, env=EnvConfig(method="ours", num_envs=8, seed=3, nthread=0))


def test_legged_gym_hyperparameters():
    cfg = rsl_rl_train_cfg(PPOConfig())
    alg = cfg["algorithm"]
    assert cfg["num_steps_per_env"] == 24 and cfg["actor"]["hidden_dims"] == [512, 256, 128]
    assert cfg["actor"]["activation"] == "elu" and cfg["critic"]["hidden_dims"] == [512, 256, 128]
    assert (alg["learning_rate"], alg["schedule"], alg["gamma"], alg["lam"], alg["num_learning_epochs"],
            alg["num_mini_batches"], alg["clip_param"], alg["entropy_coef"], alg["desired_kl"]) == \
        (1e-3, "adaptive", 0.99, 0.95, 5, 4, 0.2, 0.01, 0.01)


def test_smoke_train_resume_export(tmp_path):
    first = train(_cfg(tmp_path, 2), progress=False, install=False)
    out = first.out_dir
    assert first.completed and first.iterations == 2 and first.env_steps == 2 * 8 * 4
    assert latest_checkpoint(out)[1] == 1 and (out / "model_0.pt").is_file()
    assert list(out.glob("events.out.tfevents.*")), "no TensorBoard log"
    assert (out / "MODEL_CARD.md").is_file() and "dataset sha256 | `synthetic`" in (out / "MODEL_CARD.md").read_text()

    resumed = train(_cfg(tmp_path, 3), resume=True, progress=False, install=False)
    assert resumed.completed and resumed.iterations == 3 and resumed.env_steps == 3 * 8 * 4
    with open(out / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["iteration"]) for r in rows] == [0, 1, 2]
    assert [int(r["env_steps"]) for r in rows] == [32, 64, 96]
    # The first iteration after the resume (2) reports no reward per step: every env was
    # just reset. The card's "final" value is then the newest one reported.
    assert [math.isfinite(float(r["mean_step_reward"])) for r in rows] == [True, True, False]
    assert f"| final mean reward per step | {float(rows[1]['mean_step_reward']):.5f} |" in \
        (out / "MODEL_CARD.md").read_text()
    assert latest_checkpoint(out)[1] == 2

    # The exported TorchScript policy gives the in-memory actor's deterministic output.
    policy = load_policy(resumed.policy_path)
    assert policy.meta["method"] == "ours" and policy.meta["iterations"] == 3
    assert policy.meta["dataset_sha256"] == "synthetic"
    from policy_node.env import Go2TrackingEnv
    from policy_node.train import load_reference

    env = Go2TrackingEnv(_cfg(tmp_path, 3).env, load_reference("synthetic"))
    runner = make_runner(env, _cfg(tmp_path, 3).ppo, None)
    runner.load(str(out / "model_2.pt"))
    actor = runner.alg.get_policy().eval()
    obs = torch.randn(16, 65)
    from tensordict import TensorDict

    with torch.inference_mode():
        expected = actor(TensorDict({"policy": obs}, batch_size=[16])).numpy()
    np.testing.assert_allclose(policy(obs.numpy()), expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(policy(obs.numpy()[0]), expected[0], rtol=1e-5, atol=1e-6)
    env.close()


def test_export_of_a_fresh_actor_and_metadata_checks(tmp_path):
    actor = make_actor(hidden_dims=(32, 16), seed=0)
    meta = policy_meta("baseline", EnvConfig().observation, EnvConfig().action, ((-0.5, 1.0), (-0.5, 0.5), (-1, 1)))
    path = export_policy(actor, tmp_path / "p" / "policy.pt", meta)
    pol = load_policy(path)
    assert pol.meta["method"] == "baseline" and pol.observation.phase_time_scale == 5.0
    assert pol(np.zeros((3, 65), np.float32)).shape == (3, 12)
    with pytest.raises(PolicyLoadError):
        load_policy(tmp_path / "missing.pt")
    bad = dict(meta, obs_dim=48)
    export_policy(actor, tmp_path / "bad.pt", bad)
    with pytest.raises(PolicyLoadError, match="48"):
        load_policy(tmp_path / "bad.pt")


def test_the_model_card_names_the_dataset_relative_to_the_repo():
    from policy_node.train import REPO_ROOT, repo_relative

    assert repo_relative(REPO_ROOT / "data" / "reference_dataset.npz") == "data/reference_dataset.npz"
    assert repo_relative("synthetic") == "synthetic"
    assert repo_relative("/elsewhere/d.npz") == "/elsewhere/d.npz"
    for method in ("ours", "baseline", "baseline_dr"):
        card = (REPO_ROOT / "src/policy_node/policies" / method / "MODEL_CARD.md").read_text()
        assert "| dataset | `data/reference_dataset.npz` |" in card


def test_resume_restores_the_optimizer_and_goes_on_counting(tmp_path):
    """Adam's step count in the checkpoints goes on across a resume (a fresh optimizer
    would restart it), the iteration and env-step counts go on, and there is no
    observation normaliser to restore (fixed observation scales: the actor has only
    its MLP and action std, the checkpoint no normaliser state)."""
    updates = 5 * 2  # learning epochs x mini-batches per iteration
    train(_cfg(tmp_path, 2), progress=False, install=False)
    out = tmp_path / "run"
    first = torch.load(out / "model_1.pt", weights_only=False)
    steps_first = {float(s["step"]) for s in first["optimizer_state_dict"]["state"].values()}
    assert steps_first == {2.0 * updates}
    resumed = train(_cfg(tmp_path, 4), resume=True, progress=False, install=False)
    assert resumed.iterations == 4 and resumed.env_steps == 4 * 8 * 4
    last = torch.load(out / "model_3.pt", weights_only=False)
    assert last["iter"] == 3
    assert {float(s["step"]) for s in last["optimizer_state_dict"]["state"].values()} == {4.0 * updates}
    assert set(last) == {"actor_state_dict", "critic_state_dict", "optimizer_state_dict", "iter", "infos"}
    assert not any("normal" in k for k in last["actor_state_dict"])


def test_a_checkpoint_of_an_unfinished_run_exports_like_a_finished_one(tmp_path):
    """export_checkpoint rebuilds the actor from config.json + model_<it>.pt: the export gives
    the checkpoint's own actor output, and its metadata is the run's at that iteration."""
    from policy_node.train import CheckpointError, export_checkpoint

    train(_cfg(tmp_path, 2), progress=False, install=False)
    out = tmp_path / "run"
    path = export_checkpoint(out, tmp_path / "x" / "policy.pt", out / "model_0.pt")
    policy = load_policy(path)
    assert policy.meta["interim"] is True and policy.meta["iterations"] == 1
    assert policy.meta["env_steps"] == 8 * 4 and policy.meta["method"] == "ours"
    actor = make_actor()
    actor.load_state_dict(torch.load(out / "model_0.pt", weights_only=False)["actor_state_dict"])
    obs = torch.randn(5, 65)
    from tensordict import TensorDict

    with torch.inference_mode():
        expected = actor.eval()(TensorDict({"policy": obs}, batch_size=[5])).numpy()
    np.testing.assert_allclose(policy(obs.numpy()), expected, rtol=1e-5, atol=1e-6)
    assert load_policy(export_checkpoint(out, tmp_path / "newest.pt")).meta["iterations"] == 2
    with pytest.raises(CheckpointError, match="config.json"):
        export_checkpoint(tmp_path, tmp_path / "y.pt")
    with pytest.raises(CheckpointError, match="not found"):
        export_checkpoint(out, tmp_path / "y.pt", out / "model_9.pt")


def test_old_checkpoints_are_pruned_to_the_newest(tmp_path):
    from policy_node.train import prune_checkpoints

    for it in (0, 50, 100, 7):
        (tmp_path / f"model_{it}.pt").write_bytes(b"x")
    (tmp_path / "policy.pt").write_bytes(b"keep")
    deleted = prune_checkpoints(tmp_path, keep=1)
    assert sorted(p.name for p in deleted) == ["model_0.pt", "model_50.pt", "model_7.pt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["model_100.pt", "policy.pt"]
    cfg = _cfg(tmp_path / "t", 3)
    cfg.keep_checkpoints = 1
    train(cfg, progress=False, install=False)
    assert [p.name for p in (tmp_path / "t" / "run").glob("model_*.pt")] == ["model_2.pt"]


def test_reward_plateau_of_hand_made_curves():
    from policy_node.convergence import reward_plateau

    flat = [{"mean_reward": 10.0 + (0.01 if i % 2 else -0.01)} for i in range(100)]
    assert abs(reward_plateau(flat)) < 0.005
    # Linear 0 -> 99 over 100 iterations: the window is iterations 80..99; its first and
    # last 5 iterations average 82 and 97: (97 - 82) / 97.
    rising = [{"mean_reward": float(i)} for i in range(100)]
    assert reward_plateau(rising) == pytest.approx(15.0 / 97.0)
    assert reward_plateau(rising[:10]) is None


def test_the_rsl_rl_members_training_wraps_exist(tmp_path):
    """train() wraps rsl-rl-lib's Logger.log and reads its episode buffers (no public
    callback in the pinned version); an upgrade that renames them must fail here."""
    import importlib.metadata

    from policy_node.env import Go2TrackingEnv
    from policy_node.train import load_reference

    assert importlib.metadata.version("rsl-rl-lib") == "5.5.1"
    cfg = _cfg(tmp_path, 1)
    env = Go2TrackingEnv(cfg.env, load_reference("synthetic"))
    runner = make_runner(env, cfg.ppo, None)
    logger = runner.logger
    assert callable(logger.log)
    for name in ("ep_extras", "rewbuffer", "lenbuffer", "git_status_repos"):
        assert hasattr(logger, name), name
    env.close()


def test_a_resume_with_other_settings_than_the_run_is_refused(tmp_path):
    train(_cfg(tmp_path, 1), progress=False, install=False)
    other = _cfg(tmp_path, 2)
    other.env.velocity_feedforward = True
    with pytest.raises(ValueError, match="env.velocity_feedforward: run False, now True"):
        train(other, resume=True, progress=False, install=False)
    assert train(_cfg(tmp_path, 2), resume=True, progress=False, install=False).iterations == 2


def test_an_accepted_change_is_recorded_in_the_config_and_on_the_card(tmp_path):
    """A run that started without damping randomisation (an older config.json, which lacks
    the key) resumes with it only when the change is accepted; config.json and the model
    card record the iteration it took effect and both values."""
    import json

    first = _cfg(tmp_path, 2)
    first.env.randomization.joint_damping_range = None
    train(first, progress=False, install=False)
    stored = json.loads((tmp_path / "run" / "config.json").read_text())
    del stored["env"]["randomization"]["joint_damping_range"]  # as written before the key existed
    (tmp_path / "run" / "config.json").write_text(json.dumps(stored))
    with pytest.raises(ValueError, match=r"joint_damping_range: run None, now \[0.1, 2.0\]"):
        train(_cfg(tmp_path, 3), resume=True, progress=False, install=False)
    with pytest.raises(ValueError, match="not resume-checked"):
        train(_cfg(tmp_path, 3), resume=True, progress=False, install=False, accept_changes=("seed",))
    key = "env.randomization.joint_damping_range"
    done = train(_cfg(tmp_path, 4), resume=True, progress=False, install=False, accept_changes=(key,))
    assert done.completed and done.iterations == 4
    changes = json.loads((tmp_path / "run" / "config.json").read_text())["changes"]
    assert changes == [{"iteration": 2, "key": key, "from": None, "to": [0.1, 2.0]}]
    # A later resume with the same settings keeps the record and adds nothing.
    train(_cfg(tmp_path, 5), resume=True, progress=False, install=False)
    assert json.loads((tmp_path / "run" / "config.json").read_text())["changes"] == changes
    card = (tmp_path / "run" / "MODEL_CARD.md").read_text()
    assert "from iteration 2: `env.randomization.joint_damping_range` None -> [0.1, 2.0]" in card
    assert "uniform in [0.1, 2] N m s/rad" in card
    assert load_policy(tmp_path / "run" / "policy.pt").meta["joint_damping_range"] == [0.1, 2.0]


def test_after_a_resume_the_episode_means_wait_for_one_episode_length(tmp_path):
    """The first ceil(episode length / steps per env) iterations after a resume report no
    mean reward (the buffers hold only early-ended episodes then); a fresh run reports at once."""
    cfg = _cfg(tmp_path, 1)
    cfg.env.episode_length_s = 0.2  # 10 steps: 3 iterations of 4 steps to settle
    train(cfg, progress=False, install=False)
    more = _cfg(tmp_path, 5)
    more.env.episode_length_s = 0.2
    train(more, resume=True, progress=False, install=False)
    with open(tmp_path / "run" / "progress.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["iteration"]) for r in rows] == [0, 1, 2, 3, 4]
    reported = [r["mean_reward"] not in ("", "nan") and math.isfinite(float(r["mean_reward"])) for r in rows]
    assert reported[1:] == [False, False, False, True]  # resumed at 1: ceil(10 / 4) = 3 iterations wait
