"""The compiled tightening (chance_kernel) against the NumPy reference (chance.py)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from ccmpc_node import chance_kernel
from ccmpc_node.chance import ChanceTightener
from ccmpc_node.config import ChanceConfig
from ccmpc_node.rotations import rot_z_batch

pytestmark = pytest.mark.skipif(not chance_kernel.AVAILABLE, reason="numba is not installed")

N, DT, MU = 10, 0.02, 0.6
NOMINAL = np.array([[0.19, -0.14, -0.28], [0.19, 0.14, -0.28], [-0.19, -0.14, -0.28], [-0.19, 0.14, -0.28]])


def _inputs(rng):
    contact = rng.random((N, 4)) < 0.6
    contact[0] = [True, False, False, True]
    yaw = 0.3 + 0.05 * np.arange(N)
    Rz = rot_z_batch(yaw)
    r = NOMINAL[None] + 0.03 * rng.standard_normal((N, 4, 3))
    u = np.where(contact[:, :, None], [0.0, 0.0, 75.0] + 10.0 * rng.standard_normal((N, 4, 3)), 0.0)
    return contact, Rz, r, u


@pytest.mark.parametrize("feedback_gain", ["dare", "finite_horizon"])
@pytest.mark.parametrize("first_step", [False, True])
@pytest.mark.parametrize("yaw_step", [0.0, 0.012])
@pytest.mark.parametrize("foot_error", [(0.02, 0.02, 0.02), (0.03, 0.01, 0.005)])
def test_kernel_equals_the_numpy_reference(robot, feedback_gain, first_step, yaw_step, foot_error):
    cfg = dataclasses.replace(ChanceConfig(), feedback_gain=feedback_gain, tighten_first_step=first_step,
                              max_foot_position_error=foot_error)
    reference = ChanceTightener(cfg, MU, robot.mass, robot.inertia_body, DT, N, NOMINAL, compiled=False)
    compiled = ChanceTightener(cfg, MU, robot.mass, robot.inertia_body, DT, N, NOMINAL, compiled=True)
    rng = np.random.default_rng(7)
    for _ in range(3):
        contact, Rz, r, u = _inputs(rng)
        t_ref = reference.tighten(contact, Rz, r, u, yaw_step)
        t_new = compiled.tighten(contact, Rz, r, u, yaw_step)
        assert t_ref.max() > 0.1  # a real tightening, not all zeros
        np.testing.assert_allclose(t_new, t_ref, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(compiled.last_sigma, reference.last_sigma, rtol=1e-12, atol=1e-15)


def test_compiled_needs_numba(robot, monkeypatch):
    monkeypatch.setattr(chance_kernel, "AVAILABLE", False)
    with pytest.raises(ValueError, match="numba"):
        ChanceTightener(ChanceConfig(), MU, robot.mass, robot.inertia_body, DT, N, NOMINAL, compiled=True)
