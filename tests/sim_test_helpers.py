"""Helpers of the simulator tests of every engine (any ``SimBackend``): the Go2's stand
statics by hand, a tick loop, a scripted trajectory.

Nothing here depends on an engine: the expected torques come from the leg geometry of
``go2_common.constants``.
"""

from __future__ import annotations

import math

import numpy as np

from go2_common import constants as C
from go2_common.types import MotorCommand

G = C.GRAVITY


def gravity_compensation(total_mass: float) -> np.ndarray:
    """Feed-forward torques (12,) holding the robot at the default pose, by hand.

    Each foot carries a quarter of the weight, F = m g / 4, vertically.  In a leg's
    sagittal plane the foot sits at x = -L sin(t) - L sin(t + c), z = -L cos(t) -
    L cos(t + c) from the thigh joint, so the torques balancing an upward ground force
    F on the foot are tau_thigh = -F L (sin t + sin(t + c)), tau_calf = -F L sin(t + c).
    The foot is (side * 0.0955) m outboard of the hip (abduction, x) axis, so
    tau_hip = -side * 0.0955 F.  Leg masses and the CoM's fore-aft offset are left to
    the PD loop.
    """
    force = total_mass * G / 4.0
    t, c = C.DEFAULT_JOINT_POSITIONS[1], C.DEFAULT_JOINT_POSITIONS[2]
    tau = np.zeros(12)
    for leg in range(4):
        tau[3 * leg] = -C.LEG_SIDE_SIGN[leg] * C.THIGH_OFFSET_Y * force
        tau[3 * leg + 1] = -force * (C.THIGH_LENGTH * math.sin(t) + C.CALF_LENGTH * math.sin(t + c))
        tau[3 * leg + 2] = -force * C.CALF_LENGTH * math.sin(t + c)
    return tau


def stand_command(total_mass: float) -> MotorCommand:
    """Hold the default pose (kp 50, kd 1.5) with the hand gravity compensation."""
    return MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5, tau=gravity_compensation(total_mass))


def run(sim, ticks: int, record=lambda s: s.ground_truth()[0][2]) -> np.ndarray:
    """Step ``sim`` (any ``SimBackend``) ``ticks`` ticks; ``record(sim)`` after each (default:
    the base height, m), as an array."""
    out = []
    for _ in range(ticks):
        sim.step_tick()
        out.append(record(sim))
    return np.array(out)


def stand_heights(sim, settle_s: float, record_s: float) -> np.ndarray:
    """Reset ``sim`` standing, hold ``stand_command`` ``settle_s`` s, then return the base
    heights (m) of the next ``record_s`` s, one per tick."""
    sim.reset(seed=0, initial="standing")
    assert sim.set_motor_command(stand_command(sim.total_mass))[0]
    run(sim, int(round(settle_s / C.CONTROL_DT)))
    return run(sim, int(round(record_s / C.CONTROL_DT)))


def scripted_trajectory(sim, seed: int, payload_tick: int | None = None) -> np.ndarray:
    """300 ticks from standing (reset with ``seed``) of a scripted leg motion with a push at
    tick 100 (and a 2 kg payload at ``payload_tick``); one row per tick: ground truth and
    every LowState field."""
    sim.reset(seed=seed, initial="standing")
    rows = []
    for k in range(300):
        q = C.DEFAULT_JOINT_POSITIONS + 0.2 * math.sin(0.05 * k) * np.tile([0.0, 1.0, -1.0], 4)
        sim.set_motor_command(MotorCommand.hold(q, kp=40.0, kd=1.0, tau=gravity_compensation(sim.total_mass)))
        if k == 100:
            sim.apply_push([30.0, -10.0, 0.0], [0.0, 0.0, 2.0], duration_s=0.1)
        if k == payload_tick:
            sim.set_payload(2.0, (0.05, 0.0, 0.03))
        sim.step_tick()
        s = sim.read_state()
        rows.append(np.concatenate([*sim.ground_truth(), s.q, s.dq, s.ddq, s.tau_est, s.quaternion,
                                    s.gyroscope, s.accelerometer, s.foot_force]))
    return np.array(rows)
