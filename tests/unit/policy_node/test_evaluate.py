"""Training-environment evaluation: the RMSE helpers, the env's evaluation hooks, a short run."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch

from policy_node.env import RandomizationConfig
from policy_node.evaluate import evaluate_in_training_env, masked_rmse, mean_std
from policy_node.policy_io import export_policy, make_actor, policy_meta
from policy_node.quaternions import quat_rotate_inverse


def test_masked_rmse_by_hand():
    err = np.array([[1.0, 0.5], [-2.0, 0.5], [3.0, 0.5], [100.0, 0.5]])
    mask = np.array([[True, False], [True, False], [True, False], [False, False]])
    r = masked_rmse(err, mask)
    assert r[0] == pytest.approx(math.sqrt((1 + 4 + 9) / 3))  # the masked 100 does not count
    assert math.isnan(r[1])  # no sample
    # One column, all samples: a constant error of 0.5 gives 0.5.
    assert masked_rmse(np.full((7, 1), -0.5), np.ones((7, 1), bool))[0] == pytest.approx(0.5)


def test_mean_std_by_hand():
    assert mean_std([1.0, 2.0, 3.0, np.nan]) == pytest.approx((2.0, 1.0))  # ddof 1, NaN skipped
    assert mean_std([0.3]) == (0.3, 0.0)
    m, s = mean_std([np.nan])
    assert math.isnan(m) and math.isnan(s)


def test_fixed_command_hook(make_env, reference):
    env = make_env(method="baseline", num_envs=3, nthread=0, fixed_command=(0.5, 0.0, 0.0),
                   command_resample_s=0.04, randomization=RandomizationConfig(max_push_vel=0.0))
    i = int(reference.command_index(np.array([0.5, 0.0, 0.0])))
    assert (env.command_index == i).all()
    s = env.physics_state
    s[0, env._bq + 2] = 0.1  # env 0 falls in the next step and is reset
    for _ in range(3):
        env.step(torch.zeros(3, 12))
        # The true body-frame velocity of the last physics step (no reset in these steps for 1, 2).
        quat = s[1:, env._bq + 3:env._bq + 7] / np.linalg.norm(s[1:, env._bq + 3:env._bq + 7], axis=1,
                                                               keepdims=True)
        np.testing.assert_allclose(env.last_base_lin_vel_body[1:],
                                   quat_rotate_inverse(quat, s[1:, env._bv:env._bv + 3]), atol=1e-12)
        np.testing.assert_array_equal(env.last_base_ang_vel_body[1:], s[1:, env._bv + 3:env._bv + 6])
    assert (env.command_index == i).all()  # after a reset and past the resample interval
    with pytest.raises(ValueError, match="not a grid command"):
        make_env(num_envs=1, fixed_command=(0.25, 0.0, 0.0))


@pytest.fixture(scope="module")
def zero_policy(tmp_path_factory):
    """A TorchScript actor that outputs zeros (all parameters zero): a = q_default."""
    actor = make_actor(hidden_dims=(16,), seed=0)
    with torch.no_grad():
        for p in actor.parameters():
            p.zero_()
    from policy_node.action import ActionConfig  # noqa: PLC0415
    from policy_node.observation import ObservationConfig  # noqa: PLC0415

    def export(method):
        meta = policy_meta(method, ObservationConfig(), ActionConfig(), ((-0.5, 1.0),) * 3,
                           physics_dt=0.005, substeps=4)
        return export_policy(actor, tmp_path_factory.mktemp(method) / "policy.pt", meta)

    return export


@pytest.mark.parametrize("method", ["ours", "baseline"])
def test_short_evaluation_with_a_zero_policy(zero_policy, method):
    calls = []
    res = evaluate_in_training_env(zero_policy(method), method, episodes=2, duration_s=1.5, skip_s=1.0,
                                   dataset="synthetic", nthread=0, progress=calls.append)
    assert calls == list(range(1, 76))  # 1.5 s / 0.02 s
    for a in (res.rmse_vx, res.rmse_vy, res.rmse_wz, res.fell, res.friction):
        assert a.shape == (2,)
    assert res.duration_s == pytest.approx(1.5)
    np.testing.assert_array_equal(res.friction, 1.0)  # nominal ground (randomize=False)
    np.testing.assert_array_equal(res.added_mass_kg, 0.0)
    if method == "baseline":
        # Holding the default pose, the robot stands: |v| << 0.5, so the vx RMSE is ~ the command.
        assert not res.fell.any()
        assert np.all(np.abs(res.rmse_vx - 0.5) < 0.1)
        assert np.all(res.rmse_vy < 0.1) and np.all(res.rmse_wz < 0.3)
    ok = ~res.fell
    assert np.isfinite(res.rmse_vx[ok]).all() and np.isfinite(res.rmse_wz[ok]).all()
    d = json.loads(json.dumps(res.to_dict()))
    assert d["episodes"] == 2 and len(d["per_episode"]["rmse_vx"]) == 2 and d["command"] == [0.5, 0.0, 0.0]
    assert d["rmse_vx_mean"] is None or d["rmse_vx_mean"] == pytest.approx(float(np.nanmean(res.rmse_vx)))


def test_method_must_match_the_policy(zero_policy):
    with pytest.raises(ValueError, match="trained as"):
        evaluate_in_training_env(zero_policy("ours"), "baseline", episodes=1, duration_s=0.1,
                                 dataset="synthetic", nthread=0)


def test_randomized_friction_per_episode(zero_policy):
    res = evaluate_in_training_env(zero_policy("baseline"), "baseline", episodes=3, duration_s=0.1,
                                   dataset="synthetic", nthread=0, randomize=True)
    assert res.friction.min() >= 0.5 and res.friction.max() <= 1.25 and np.ptp(res.friction) > 0
