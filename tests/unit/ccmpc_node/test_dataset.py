"""Reference dataset: schema, save/load, lookup on a small grid."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ccmpc_node.config import CcmpcConfig
from ccmpc_node.controller import CcmpcController
from ccmpc_node.dataset import (
    SCHEMA_VERSION,
    STEP_FIELDS,
    ReferenceDataset,
    command_grid,
    dataset_meta,
    generate_reference_dataset,
    periodicity_report,
    grid_axis,
    save_dataset,
)
from ccmpc_node.errors import DatasetError


def test_paper_grid_size():
    gx, gy, gw, cmds = command_grid()
    assert (gx.size, gy.size, gw.size) == (16, 11, 21)
    assert cmds.shape == (3696, 3)
    np.testing.assert_allclose(gx[[0, -1]], [-0.5, 1.0])
    assert 0.3 in gx  # exact decimals
    with pytest.raises(ValueError):
        grid_axis(0.0, 0.25, 0.1)


@pytest.fixture(scope="module")
def small(tmp_path_factory, request):
    from ccmpc_node.config import RobotParams

    robot = RobotParams(mass=15.0, inertia_body=np.diag([0.19, 0.5, 0.53]))
    ctrl = CcmpcController(CcmpcConfig(), robot)
    gx, gy, gw, cmds = command_grid((0.0, 0.5), (0.0, 0.0), (-0.5, 0.5), 0.5)  # 2 x 1 x 3
    data = generate_reference_dataset(ctrl, cmds, (gx, gy, gw), progress=False)
    path = tmp_path_factory.mktemp("ds") / "ref.npz"
    sha = save_dataset(path, data, dataset_meta(ctrl))
    return path, data, cmds, sha


def test_schema_and_shapes(small):
    path, data, cmds, sha = small
    assert len(sha) == 64
    with np.load(path) as f:
        schema = json.loads(str(f["schema"]))
        meta = json.loads(str(f["meta"]))
        assert schema["version"] == SCHEMA_VERSION
        assert set(STEP_FIELDS) <= set(schema["per_step"])
        assert meta["chance_constrained"] is True
        for name, (shape, dtype) in STEP_FIELDS.items():
            assert f[name].shape == (6, 20) + shape and f[name].dtype == np.dtype(dtype)
    assert np.all(data["status"] <= 1)  # solved everywhere
    # The stored cycle follows one warm-up cycle: it starts in its own frame (origin,
    # yaw 0), near the desired state, and its mean velocity is the command (periodic).
    for c, cmd in enumerate(cmds):
        np.testing.assert_allclose(data["base_pos"][c, 0, :2], [0.0, 0.0], atol=1e-6)
        assert abs(data["base_rpy"][c, 0, 2]) < 1e-6
        assert abs(data["base_pos"][c, 0, 2] - 0.30) < 0.02
        np.testing.assert_allclose(data["cycle_mean_velocity"][c], cmd, atol=0.01)
        # One cycle later the state repeats (velocity of the next cycle's first step).
        np.testing.assert_allclose(data["base_lin_vel_body"][c, 0, :2], cmd[:2], atol=0.1)
    report = periodicity_report(data)
    assert report["max_rel_velocity_error"] < 0.02 and report["max_yaw_rate_error"] < 0.02
    # Trot contact pattern and phase time left at step 0 and 5 (t = 0.1 s).
    np.testing.assert_array_equal(data["contact"][:, 0], [[1, 0, 0, 1]] * 6)
    np.testing.assert_allclose(data["phase_time_left"][:, 5], 0.1, atol=1e-6)


def test_lookup_nearest_command_and_phase(small):
    path, data, cmds, _ = small
    ds = ReferenceDataset.load(path)
    s = ds.lookup([0.45, 0.3, -0.2], 0.4 * 3 + 0.105)  # -> (0.5, 0.0, -0.5)? no: wz -0.2 -> 0.0
    np.testing.assert_allclose(s.command, [0.5, 0.0, 0.0])
    assert s.step_index == 5  # floor(0.105 / 0.02)
    c = int(np.nonzero(np.all(np.isclose(cmds, [0.5, 0.0, 0.0]), axis=1))[0][0])
    assert s.command_index == c
    np.testing.assert_allclose(s.q_ref, data["q_ref"][c, 5], atol=1e-6)
    np.testing.assert_allclose(s.grf, data["grf"][c, 5].reshape(4, 3), atol=1e-6)
    # Out-of-grid commands clamp to the edge; batch lookup agrees.
    assert ds.lookup([5.0, 0.0, -5.0], 0.0).command_index == ds.command_index([0.5, 0.0, -0.5])
    b = ds.lookup_batch(np.array([[0.45, 0.3, -0.2], [0.0, 0.0, 0.4]]), np.array([1.305, 0.39]))
    assert list(b["step_index"]) == [5, 19]
    np.testing.assert_allclose(b["tau_ff"][0], data["tau_ff"][c, 5])


def test_missing_or_bad_file(tmp_path):
    with pytest.raises(DatasetError):
        ReferenceDataset.load(tmp_path / "nope.npz")
    np.savez(tmp_path / "bad.npz", commands=np.zeros((1, 3)))
    with pytest.raises(DatasetError):
        ReferenceDataset.load(tmp_path / "bad.npz")


def test_save_is_deterministic(small, tmp_path):
    path, data, cmds, sha = small
    from ccmpc_node.dataset import sha256_file

    other = tmp_path / "again.npz"
    ds = ReferenceDataset.load(path)
    assert save_dataset(other, data, ds.meta) == sha256_file(path)


def test_two_worker_processes_give_the_same_cycles():
    ctrl = CcmpcController.from_model(CcmpcConfig())
    gx, gy, gw, cmds = command_grid((0.0, 0.5), (0.0, 0.0), (0.0, 0.0), 0.5)  # 2 commands
    serial = generate_reference_dataset(ctrl, cmds, (gx, gy, gw), progress=False)
    parallel = generate_reference_dataset(ctrl, cmds, (gx, gy, gw), progress=False, workers=2)
    for name in ("tau_ff", "q_ref", "base_pos", "cycle_mean_velocity", "status"):
        np.testing.assert_allclose(parallel[name], serial[name], rtol=0, atol=1e-9)
