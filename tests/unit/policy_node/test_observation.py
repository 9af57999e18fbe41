"""The 65-dim observation: layout and scales against a hand-built vector, batch = single."""

from __future__ import annotations

import math

import numpy as np
import pytest

from go2_common import constants as C
from go2_common.rotations import projected_gravity, rpy_to_quaternion
from policy_node.observation import (OBS_DIM, OBSERVATION_LAYOUT, ObservationConfig, build_observation,
                                     build_observation_batch, projected_gravity_batch, split_observation)


def _inputs():
    q = C.DEFAULT_JOINT_POSITIONS + 0.01 * np.arange(12)
    return dict(
        base_ang_vel=np.array([0.4, -0.8, 1.2]),
        quat_wxyz=np.array([1.0, 0.0, 0.0, 0.0]),
        command=np.array([0.5, -0.25, 1.0]),
        joint_pos=q,
        joint_vel=np.arange(12) - 6.0,
        previous_action=0.1 * np.arange(12),
        ref_joint_pos=C.DEFAULT_JOINT_POSITIONS - 0.02 * np.arange(12),
        ref_contact=np.array([1.0, 0.0, 0.0, 1.0]),
        phase_time_left=np.array([0.2, 0.1, 0.04, 0.0]),
    )


def test_layout_table():
    names = [n for n, _ in OBSERVATION_LAYOUT]
    assert names == ["base_ang_vel", "projected_gravity", "command", "joint_pos", "joint_vel",
                     "previous_action", "ref_joint_pos", "ref_contact", "phase_time_left"]
    sizes = [s.stop - s.start for _, s in OBSERVATION_LAYOUT]
    assert sizes == [3, 3, 3, 12, 12, 12, 12, 4, 4]
    assert OBSERVATION_LAYOUT[0][1].start == 0 and OBSERVATION_LAYOUT[-1][1].stop == OBS_DIM == 65
    for (_, a), (_, b) in zip(OBSERVATION_LAYOUT, OBSERVATION_LAYOUT[1:]):
        assert a.stop == b.start


def test_against_hand_built_vector():
    # Written out by hand from the documented layout and scales (ang vel 0.25, gravity 1,
    # command (2, 2, 0.25), q - q_default 1, dq 0.05, previous action 1, q_ref - q_default 1,
    # contact 1, phase time left 5).
    expected = np.array(
        [0.1, -0.2, 0.3,
         0.0, 0.0, -1.0,
         1.0, -0.5, 0.25]
        + [0.01 * i for i in range(12)]
        + [0.05 * (i - 6.0) for i in range(12)]
        + [0.1 * i for i in range(12)]
        + [-0.02 * i for i in range(12)]
        + [1.0, 0.0, 0.0, 1.0]
        + [1.0, 0.5, 0.2, 0.0], dtype=np.float32)
    obs = build_observation(**_inputs())
    assert obs.shape == (65,) and obs.dtype == np.float32
    np.testing.assert_allclose(obs, expected, atol=1e-6)


def test_batch_is_the_same_code_path():
    rng = np.random.default_rng(3)
    singles, batch_in = [], {k: [] for k in _inputs()}
    for _ in range(5):
        inp = {k: v + rng.normal(0.0, 0.1, v.shape) for k, v in _inputs().items()}
        singles.append(build_observation(**inp))
        for k, v in inp.items():
            batch_in[k].append(v)
    batch = build_observation_batch(**{k: np.stack(v) for k, v in batch_in.items()})
    np.testing.assert_array_equal(batch, np.stack(singles))


def test_projected_gravity_matches_rotations_module():
    rng = np.random.default_rng(0)
    quats = np.stack([rpy_to_quaternion(rng.uniform(-1, 1, 3)) * rng.uniform(0.5, 2.0) for _ in range(20)])
    expected = np.stack([projected_gravity(q) for q in quats])
    np.testing.assert_allclose(projected_gravity_batch(quats), expected, atol=1e-12)
    # Tilted by 30 deg roll: gravity has a -y... component in the body frame.
    g = projected_gravity_batch(rpy_to_quaternion([math.radians(30), 0, 0])[None])[0]
    np.testing.assert_allclose(g, [0.0, -0.5, -math.sqrt(3) / 2], atol=1e-12)


def test_scales_are_configurable_and_clipped():
    cfg = ObservationConfig(joint_vel_scale=1.0, clip=5.0)
    inp = _inputs()
    inp["joint_vel"] = np.full(12, 100.0)
    obs = split_observation(build_observation(**inp, config=cfg))
    np.testing.assert_array_equal(obs["joint_vel"], np.full(12, 5.0, dtype=np.float32))
    with pytest.raises(ValueError):
        ObservationConfig(command_scale=(1.0, 1.0))
