"""The node's ROS-free core: observation from LowState + MPC output, NaN safety, fallbacks."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from go2_common import constants as C
from go2_common.types import MPC_STATUS_NOT_READY, LowStateData, MpcOutputData
from policy_node.action import action_to_joint_targets
from policy_node.env import EnvConfig
from policy_node.inference import PolicyInference
from policy_node.node_config import PolicyNodeConfig
from policy_node.observation import OBS_SLICES, build_observation
from policy_node.policy_io import META_FILE, export_policy, load_policy, make_actor, policy_meta, resolve_policy_path

RANGE = ((-0.5, 1.0), (-0.5, 0.5), (-1.0, 1.0))


@pytest.fixture(scope="module")
def policy_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("pol") / "policy.pt"
    meta = policy_meta("ours", EnvConfig().observation, EnvConfig().action, RANGE)
    return export_policy(make_actor(hidden_dims=(64, 32), seed=1), path, meta)


def _lowstate(tick=10, **kw):
    d = dict(tick=tick, stamp=tick * 0.002, q=C.DEFAULT_JOINT_POSITIONS + 0.01, dq=np.full(12, 0.1),
             quaternion=np.array([1.0, 0.0, 0.0, 0.0]), gyroscope=np.array([0.1, 0.0, -0.1]),
             accelerometer=np.array([0.0, 0.0, 9.81]))
    d.update(kw)
    return LowStateData(**d)


def _mpc(tick=9, **kw):
    d = dict(tick=tick, stamp=tick * 0.002, tau_ff=np.zeros(12), q_ref=C.DEFAULT_JOINT_POSITIONS + 0.05,
             contact=np.array([1.0, 0.0, 0.0, 1.0]), phase_time_left=np.array([0.1, 0.1, 0.1, 0.1]))
    d.update(kw)
    return MpcOutputData(**d)


def test_step_uses_the_training_observation_and_action_mapping(policy_file):
    pol = load_policy(policy_file)
    core = PolicyInference(pol)
    state, mpc = _lowstate(), _mpc(command=np.array([0.5, 0.0, 0.2]))
    res = core.step(state, mpc)  # the command is the MPC's
    expected_obs = build_observation(state.gyroscope, state.quaternion, [0.5, 0.0, 0.2], state.q, state.dq,
                                     np.zeros(12), mpc.q_ref, mpc.contact, mpc.phase_time_left)
    np.testing.assert_array_equal(res.observation, expected_obs)
    raw = pol(expected_obs)
    np.testing.assert_allclose(res.target, action_to_joint_targets(raw), atol=1e-12)
    assert res.ok and res.used_mpc_reference and res.inference_time_ms > 0
    # The next observation carries this raw action as the previous action.
    res2 = core.step(_lowstate(20), _mpc(19, command=np.array([0.5, 0.0, 0.2])))
    np.testing.assert_allclose(res2.observation[OBS_SLICES["previous_action"]], raw, atol=1e-6)
    assert set(core.timing_summary()) == {"median_ms", "p99_ms", "max_ms"}


def test_default_reference_and_command_clip(policy_file):
    core = PolicyInference(load_policy(policy_file))
    far = np.array([3.0, -2.0, 0.0])
    for mpc in (None, _mpc(status=MPC_STATUS_NOT_READY, command=far), _mpc(q_ref=np.full(12, np.nan), command=far)):
        res = core.step(_lowstate(0), mpc)
        assert res.ok and not res.used_mpc_reference
        obs = res.observation
        np.testing.assert_allclose(obs[OBS_SLICES["ref_joint_pos"]], 0.0)
        np.testing.assert_allclose(obs[OBS_SLICES["ref_contact"]], 0.0)
        np.testing.assert_allclose(obs[OBS_SLICES["phase_time_left"]], 0.0)
        np.testing.assert_allclose(obs[OBS_SLICES["command"]], 0.0)  # no usable output: standing
    # A usable output's command, clipped to the policy's command range (scales 2, 2, 0.25).
    res = core.step(_lowstate(10), _mpc(command=far))
    np.testing.assert_allclose(res.observation[OBS_SLICES["command"]], [2.0 * 1.0, 2.0 * -0.5, 0.0])
    res = core.step(_lowstate(20), _mpc(19, command=np.array([np.nan, 0.2, 0.4])))
    np.testing.assert_allclose(res.observation[OBS_SLICES["command"]], [0.0, 2.0 * 0.2, 0.25 * 0.4])


@pytest.mark.filterwarnings("ignore::DeprecationWarning")
def test_never_nan(policy_file, tmp_path):
    core = PolicyInference(load_policy(policy_file))
    bad = core.step(_lowstate(q=np.full(12, np.nan)), _mpc())
    assert not bad.ok and "q" in bad.reason
    np.testing.assert_array_equal(bad.target, C.DEFAULT_JOINT_POSITIONS)  # no good action yet
    good = core.step(_lowstate(), _mpc())
    bad = core.step(_lowstate(quaternion=np.zeros(4)), _mpc())
    assert not bad.ok and np.array_equal(bad.target, good.target)
    bad = core.step(_lowstate(gyroscope=np.array([1.0, 2.0])), _mpc(command=np.array([np.nan, 0, 0])))
    assert not bad.ok and np.all(np.isfinite(bad.target))

    # A network that outputs NaN: the last good target, and stats say so.
    class NanNet(torch.nn.Module):
        def forward(self, x: torch.Tensor) -> torch.Tensor:
            return torch.full((x.shape[0], 12), float("nan"))

    path = tmp_path / "nan.pt"
    meta = policy_meta("ours", EnvConfig().observation, EnvConfig().action, RANGE)
    torch.jit.save(torch.jit.script(NanNet()), str(path), _extra_files={META_FILE: json.dumps(meta)})
    nan_core = PolicyInference(load_policy(path))
    res = nan_core.step(_lowstate(), _mpc())
    assert not res.ok and np.array_equal(res.target, C.DEFAULT_JOINT_POSITIONS)
    assert nan_core.stats["nan_outputs"] == 1


def test_policy_path_resolution(policy_file, tmp_path, monkeypatch):
    assert resolve_policy_path("ours", str(policy_file)) == policy_file
    dest = tmp_path / "src" / "policy_node" / "policies" / "baseline" / "policy.pt"
    dest.parent.mkdir(parents=True)
    dest.write_bytes(policy_file.read_bytes())
    monkeypatch.setenv("GO2_REPO_ROOT", str(tmp_path))
    assert resolve_policy_path("baseline") == dest
    with pytest.raises(Exception, match="train it"):
        resolve_policy_path("no_such_method")


def test_node_parameter_file():
    from pathlib import Path

    from go2_common.config import config_from_dict, load_ros_parameters

    yaml_path = Path(__file__).resolve().parents[3] / "src/policy_node/config/policy_node.yaml"
    cfg = config_from_dict(PolicyNodeConfig, load_ros_parameters(yaml_path, "policy"))
    assert cfg.mode == "lockstep" and cfg.policy_period_ticks == 10 and cfg.mpc_latency_ticks == 1  # the policy reads MPC k - 1
