"""The compiled motor check and PD law (sim_bridge_node.motor_kernel) against the NumPy
reference in motor_command, on valid commands and on every kind of invalid one."""

from __future__ import annotations

import numpy as np
import pytest

from go2_common import constants as C
from go2_common.types import MOTOR_MODE_OFF, MOTOR_MODE_SERVO, MotorCommand
from sim_bridge_node import motor_command as M
from sim_bridge_node import motor_kernel as K

pytestmark = pytest.mark.skipif(not K.AVAILABLE, reason="numba missing")


def _valid(rng) -> MotorCommand:
    lo, hi = C.JOINT_LOWER_LIMITS, C.JOINT_UPPER_LIMITS
    return MotorCommand(q=rng.uniform(lo, hi), dq=rng.uniform(-20, 20, 12), kp=rng.uniform(0, 60, 12),
                        kd=rng.uniform(0, 3, 12), tau=rng.uniform(-1.5, 1.5, 12) * C.TORQUE_LIMITS,
                        mode=np.full(12, MOTOR_MODE_SERVO))


def _numpy_verdict(cmd, margin=0.1) -> bool:
    """The NumPy path alone (the kernel switched off)."""
    saved, K.AVAILABLE = K.AVAILABLE, False
    try:
        return M.validate_motor_command(cmd, margin)[0]
    finally:
        K.AVAILABLE = saved


def _cases():
    rng = np.random.default_rng(7)
    cases = [_valid(rng) for _ in range(50)]
    for field, value in [("q", np.nan), ("dq", np.inf), ("kp", -1.0), ("kp", C.MAX_MOTOR_KP + 1),
                         ("kd", np.nan), ("tau", 2.5 * C.TORQUE_LIMITS[2]), ("mode", 0.5), ("mode", 2.0),
                         ("dq", C.JOINT_VELOCITY_LIMIT + 0.1), ("q", C.JOINT_UPPER_LIMITS[2] + 0.2),
                         ("q", C.JOINT_UPPER_LIMITS[2] + 0.05)]:
        for motor in (0, 5, 11):
            cmd = _valid(rng)
            arr = getattr(cmd, field).astype(float)
            arr[motor] = value
            setattr(cmd, field, arr)
            cases.append(cmd)
    # kp = 0: the position target is unused (damping), but must still be finite.
    damping = MotorCommand.damping(2.0)
    damping.q = np.full(12, 9.0)
    cases.append(damping)
    nan_q = MotorCommand.damping(2.0)
    nan_q.q = np.full(12, np.nan)
    cases.append(nan_q)
    off = _valid(rng)
    off.mode = np.array([MOTOR_MODE_OFF, MOTOR_MODE_SERVO] * 6)
    cases.append(off)
    return cases


def test_the_compiled_verdict_is_the_numpy_one():
    lower, upper = M._bounds(0.1)
    verdicts = [(K.command_ok(c, lower, upper), _numpy_verdict(c)) for c in _cases()]
    assert all(k == n for k, n in verdicts), [i for i, (k, n) in enumerate(verdicts) if k != n]
    # Both kinds occur.
    assert {n for _, n in verdicts} == {True, False}


def test_a_malformed_command_is_no_valid_one_and_the_reason_comes_from_numpy():
    cmd = MotorCommand()
    cmd.q = np.zeros(11)
    lower, upper = M._bounds(0.1)
    assert not K.command_ok(cmd, lower, upper)
    assert M.validate_motor_command(cmd) == (False, "q: shape (11,), expected (12,)")
    cmd = _valid(np.random.default_rng(1))
    cmd.kd = cmd.kd.copy()
    cmd.kd[3] = np.nan
    assert M.validate_motor_command(cmd) == (False, "kd: NaN or inf at motor 3")


def test_the_compiled_torque_is_the_numpy_one_to_the_bit():
    rng = np.random.default_rng(3)
    for cmd in [c for c in _cases() if _numpy_verdict(c)]:
        q, dq = rng.uniform(-2, 2, 12), rng.uniform(-25, 25, 12)
        saved, K.AVAILABLE = K.AVAILABLE, False
        try:
            reference = M.motor_torque(cmd, q, dq)
        finally:
            K.AVAILABLE = saved
        np.testing.assert_array_equal(M.motor_torque(cmd, q, dq), reference)
    # And by hand: 28 (0.1 - 0) + 1 (0 - 2) + 0.5 = 1.3 N m; servo off gives 0.
    cmd = MotorCommand(q=np.full(12, 0.1), kp=np.full(12, 28.0), kd=np.ones(12), tau=np.full(12, 0.5),
                       mode=np.array([MOTOR_MODE_SERVO] * 11 + [MOTOR_MODE_OFF]))
    tau = M.motor_torque(cmd, np.zeros(12), np.full(12, 2.0))
    np.testing.assert_allclose(tau[:11], 1.3, rtol=0, atol=1e-12)
    assert tau[11] == 0.0
