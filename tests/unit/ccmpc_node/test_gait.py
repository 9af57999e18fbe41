"""Gait scheduler against hand-computed contact sequences and phase times."""

from __future__ import annotations

import numpy as np

from ccmpc_node.config import GaitConfig
from ccmpc_node.gait import GaitScheduler


def test_trot_contact_and_phase_time_left_by_hand():
    g = GaitScheduler(GaitConfig(), horizon=10, dt=0.02)
    # t = 0: FR, RL phase 0 (stance, 0.2 s left); FL, RR phase 0.5 (swing starts, 0.2 s left).
    s = g.evaluate(0.0)
    np.testing.assert_array_equal(s.contact, [True, False, False, True])
    np.testing.assert_allclose(s.phase_time_left, [0.2, 0.2, 0.2, 0.2], atol=1e-9)
    np.testing.assert_allclose(s.swing_fraction, [0.0, 0.0, 0.0, 0.0], atol=1e-9)
    # t = 0.05: FR phase 0.125 (stance, 0.15 s left); FL phase 0.625 -> swing 25 %.
    s = g.evaluate(0.05)
    np.testing.assert_allclose(s.phase_time_left, [0.15] * 4, atol=1e-9)
    np.testing.assert_allclose(s.swing_fraction, [0.0, 0.25, 0.25, 0.0], atol=1e-9)
    # Horizon from t = 0.05: steps at 0.05 + 0.02 k; FR stance while t < 0.2,
    # i.e. k = 0..7 (0.05 .. 0.19), swing for k = 8, 9 (0.21, 0.23).
    expected_fr = [True] * 8 + [False] * 2
    np.testing.assert_array_equal(s.contact_sequence[:, 0], expected_fr)
    np.testing.assert_array_equal(s.contact_sequence[:, 3], expected_fr)
    np.testing.assert_array_equal(s.contact_sequence[:, 1], [not c for c in expected_fr])
    np.testing.assert_array_equal(s.contact_sequence[:, 2], [not c for c in expected_fr])
    # Boundary t = 0.2 (a float sum): FR lifts off exactly then, FL touches down.
    s = g.evaluate(0.1 + 0.1)
    np.testing.assert_array_equal(s.contact, [False, True, True, False])
    np.testing.assert_allclose(s.phase_time_left, [0.2] * 4, atol=1e-9)
    # t = 0.39: FR in swing 95 %, 0.01 s left; FL in stance 0.01 s left.
    s = g.evaluate(0.39)
    np.testing.assert_allclose(s.phase_time_left, [0.01] * 4, atol=1e-9)
    np.testing.assert_allclose(s.swing_fraction, [0.95, 0.0, 0.0, 0.95], atol=1e-9)
    # Periodic.
    a, b = g.evaluate(0.13), g.evaluate(0.13 + 4 * 0.4)
    np.testing.assert_array_equal(a.contact_sequence, b.contact_sequence)
    np.testing.assert_allclose(a.phase_time_left, b.phase_time_left, atol=1e-9)


def test_phase_offsets_and_duty_are_parameters():
    cfg = GaitConfig(cycle_time=1.0, duty_factor=0.75, phase_offsets=(0.0, 0.25, 0.5, 0.75))
    g = GaitScheduler(cfg, horizon=4, dt=0.25)
    s = g.evaluate(0.1)
    # phases 0.1, 0.35, 0.6, 0.85 -> stance, stance, stance, swing.
    np.testing.assert_array_equal(s.contact, [True, True, True, False])
    np.testing.assert_allclose(s.phase_time_left, [0.65, 0.40, 0.15, 0.15], atol=1e-9)
    np.testing.assert_allclose(s.phase_fraction, [0.1 / 0.75, 0.35 / 0.75, 0.6 / 0.75, 0.1 / 0.25], atol=1e-9)


def test_standing_mode_is_all_stance():
    g = GaitScheduler(GaitConfig(stand_when_idle=True), horizon=10, dt=0.02)
    s = g.evaluate(0.3, standing=True)
    assert s.standing and s.contact.all() and s.contact_sequence.all()
    assert g.is_idle(np.zeros(3)) and not g.is_idle(np.array([0.1, 0.0, 0.0]))
