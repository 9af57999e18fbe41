"""Raibert foothold and swing trajectory against hand computations."""

from __future__ import annotations

import math

import numpy as np

from ccmpc_node.config import FootholdConfig
from ccmpc_node.footholds import FootholdPlanner, raibert_foothold, swing_trajectory


def test_raibert_hand_case():
    # Hip at (0.3, -0.14); v = (0.6, 0.1), v_cmd = (0.5, 0.0), wz = 0.8, T_st = 0.2,
    # k = 0.03, h = 0.3, g = 9.81:
    #   x: 0.3 + 0.6*0.1 + 0.03*0.1 + 0.5*0.3/9.81*(0.1*0.8)  = 0.3 + 0.06 + 0.003 + 0.0012232
    #   y: -0.14 + 0.1*0.1 + 0.03*0.1 - 0.5*0.3/9.81*(0.6*0.8) = -0.14 + 0.01 + 0.003 - 0.0073394
    c = 0.5 * 0.3 / 9.81
    expected = np.array([0.3 + 0.06 + 0.003 + c * 0.08, -0.14 + 0.01 + 0.003 - c * 0.48])
    got = raibert_foothold(np.array([0.3, -0.14]), np.array([0.6, 0.1, 0.0]), np.array([0.5, 0.0, 0.0]),
                           0.8, 0.2, 0.03, 0.3, 9.81)
    np.testing.assert_allclose(got, expected, atol=1e-12)
    # Clamp of the offset.
    got = raibert_foothold(np.zeros(2), np.array([5.0, 0.0]), np.zeros(2), 0.0, 0.2, 0.03, 0.3, 9.81,
                           max_offset=0.15)
    np.testing.assert_allclose(got, [0.15, 0.0])


def test_planner_projects_hip_with_the_command():
    cfg = FootholdConfig(velocity_gain=0.0, centrifugal_term=False)
    pl = FootholdPlanner(cfg, stance_time=0.2, height=0.3, gravity=9.81)
    # Base at (1, 2), yaw 0, v = v_cmd = (0.5, 0), wz = 0.5, FR touches down in 0.1 s:
    # hip_td = base + v_cmd*0.1 + Rz(0.05) nominal; foothold = hip_td + v*T/2 = + (0.05, 0).
    nom = pl.nominal_xy[0]
    yaw = 0.5 * 0.1
    hip = np.array([1.0 + 0.05 + math.cos(yaw) * nom[0] - math.sin(yaw) * nom[1],
                    2.0 + math.sin(yaw) * nom[0] + math.cos(yaw) * nom[1]])
    f = pl.footholds(np.array([1.0, 2.0, 0.3]), 0.0, np.array([0.5, 0, 0]), np.array([0.5, 0, 0]), 0.5,
                     np.full(4, 0.1), np.full(4, 0.022))
    np.testing.assert_allclose(f[0, :2], hip + [0.05, 0.0], atol=1e-12)
    assert f[0, 2] == 0.022


def test_swing_trajectory_endpoints_apex_and_velocity():
    p0 = np.array([0.0, 0.0, 0.02])
    p1 = np.array([0.2, -0.1, 0.05])
    T, apex = 0.2, 0.08
    pos, vel = swing_trajectory(p0, p1, np.array(0.0), T, apex)
    np.testing.assert_allclose(pos, p0)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)
    pos, vel = swing_trajectory(p0, p1, np.array(1.0), T, apex)
    np.testing.assert_allclose(pos, p1)
    np.testing.assert_allclose(vel, 0.0, atol=1e-12)
    pos, _ = swing_trajectory(p0, p1, np.array(0.5), T, apex)
    # Mid-swing: xy half way (Bezier at s = 0.5), z at the apex above max(z0, z1).
    np.testing.assert_allclose(pos, [0.1, -0.05, 0.05 + 0.08], atol=1e-12)
    # Velocity = d pos / dt (finite differences in s, dt = T ds).
    for s in (0.2, 0.45, 0.7):
        ds = 1e-6
        pa, _ = swing_trajectory(p0, p1, np.array(s - ds), T, apex)
        pb, _ = swing_trajectory(p0, p1, np.array(s + ds), T, apex)
        _, v = swing_trajectory(p0, p1, np.array(s), T, apex)
        np.testing.assert_allclose(v, (pb - pa) / (2 * ds * T), rtol=1e-5, atol=1e-7)
    # Batched over legs.
    pos, vel = swing_trajectory(np.tile(p0, (4, 1)), np.tile(p1, (4, 1)), np.array([0, 0.5, 1, 0.25]), T, apex)
    assert pos.shape == vel.shape == (4, 3)
