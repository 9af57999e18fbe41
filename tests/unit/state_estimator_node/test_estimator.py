"""StateEstimator on synthetic trotting trajectories generated here (ground truth known)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from go2_common.constants import CONTROL_DT, DEFAULT_JOINT_POSITIONS, FOOT_RADIUS, LYING_JOINT_POSITIONS
from go2_common.leg_kinematics import foot_positions_base
from go2_common.types import EstimatedStateData, LowStateData

from state_estimator_node.config import ContactConfig, KalmanConfig
from state_estimator_node.contact import contact_probability
from state_estimator_node.estimator import StateEstimator, foot_kinematics_base

GRAVITY = np.array([0.0, 0.0, -9.81])
STANCE = 0.2  # s, each diagonal pair: trot with 0.4 s cycle, 0.5 duty
PAIR_A = np.array([1.0, 0.0, 0.0, 1.0])  # FR + RL
PAIR_B = 1.0 - PAIR_A


class Trot:
    """Base at constant velocity and yaw rate with a fixed small tilt; feet trotting.

    Stance feet are fixed in the world on the ground (centre at FOOT_RADIUS);
    swing feet move from lift-off to the next touch-down in a straight line with a
    sinusoidal height bump.  All relative quantities are derived exactly.
    """

    def __init__(self, v=(0.4, -0.1, 0.0), yaw_rate=0.3, height=0.30, tilt_rpy=(0.04, -0.03, 0.0)):
        self.v = np.asarray(v, float)
        self.yaw_rate = yaw_rate
        self.height = height
        self.r0 = Rotation.from_euler("xyz", tilt_rpy)
        nominal = foot_positions_base(DEFAULT_JOINT_POSITIONS)
        self.nominal_xy = nominal[:, :2]
        self._touchdowns: dict[tuple[int, int], np.ndarray] = {}

    def base(self, t):
        p = np.array([0.0, 0.0, self.height]) + self.v * t
        rot = Rotation.from_euler("z", self.yaw_rate * t) * self.r0
        return p, rot

    def _touchdown(self, leg, k):
        """World position of leg's foot during its k-th stance (stance centred at its mid time)."""
        key = (leg, k)
        if key not in self._touchdowns:
            self._touchdowns[key] = self._compute_touchdown(leg, k)
        return self._touchdowns[key].copy()

    def _compute_touchdown(self, leg, k):
        start = k * 2 * STANCE + (0.0 if PAIR_A[leg] else STANCE)
        mid = start + STANCE / 2
        p, _ = self.base(mid)
        yaw = Rotation.from_euler("z", self.yaw_rate * mid)
        off = yaw.apply(np.array([*self.nominal_xy[leg], 0.0]))
        return np.array([p[0] + off[0], p[1] + off[1], FOOT_RADIUS])

    def foot(self, leg, t):
        """(world position, in stance?) of a foot at time t."""
        shift = 0.0 if PAIR_A[leg] else STANCE
        tau = t - shift
        k = int(np.floor(tau / (2 * STANCE)))
        local = tau - k * 2 * STANCE
        if local < STANCE:
            return self._touchdown(leg, k), True, local / STANCE
        s = (local - STANCE) / STANCE
        a, b = self._touchdown(leg, k), self._touchdown(leg, k + 1)
        pos = (1 - s) * a + s * b
        pos[2] += 0.06 * np.sin(np.pi * s)
        return pos, False, s

    def sample(self, t, h=1e-5):
        p_b, rot = self.base(t)
        R = rot.as_matrix()
        omega_world = np.array([0.0, 0.0, self.yaw_rate])
        omega_body = R.T @ omega_world
        p_rel = np.zeros((4, 3))
        v_rel = np.zeros((4, 3))
        stance = np.zeros(4)
        phase = np.zeros(4)
        for leg in range(4):
            pf, st, ph = self.foot(leg, t)
            pf_plus, _, _ = self.foot(leg, t + h)
            pf_minus, _, _ = self.foot(leg, t - h)
            vf = np.zeros(3) if st else (pf_plus - pf_minus) / (2 * h)
            p_rel[leg] = R.T @ (pf - p_b)
            # d/dt (R^T d) = R^T d' - omega_b x (R^T d)
            v_rel[leg] = R.T @ (vf - self.v) - np.cross(omega_body, p_rel[leg])
            stance[leg] = 1.0 if st else 0.0
            phase[leg] = ph if st else np.nan
        quat_xyzw = rot.as_quat()
        quat = np.array([quat_xyzw[3], *quat_xyzw[:3]])
        accel_body = R.T @ (np.zeros(3) - GRAVITY)  # constant velocity: specific force = -g
        return dict(p=p_b, R=R, quat=quat, omega_body=omega_body, accel=accel_body, p_rel=p_rel, v_rel=v_rel, stance=stance, phase=phase)


def run(
    est: StateEstimator,
    traj: Trot,
    duration=3.0,
    seed=0,
    noise=True,
    corrupt_swing=None,
    trust_corrupted=False,
):
    rng = np.random.default_rng(seed)
    n = int(round(duration / CONTROL_DT))
    v_err, p_true, outs = [], [], []
    for k in range(n):
        t = k * CONTROL_DT
        s = traj.sample(t)
        p_rel, v_rel = s["p_rel"].copy(), s["v_rel"].copy()
        accel, gyro = s["accel"].copy(), s["omega_body"].copy()
        if noise:
            p_rel += rng.normal(0.0, 0.002, p_rel.shape)
            v_rel += rng.normal(0.0, 0.05, v_rel.shape)
            accel += rng.normal(0.0, 0.1, 3)
            gyro += rng.normal(0.0, 0.01, 3)
        force = 60.0 * s["stance"] + (rng.normal(0.0, 1.0, 4) if noise else 0.0)
        contact = contact_probability(s["stance"], force, s["phase"], est.contact_config)
        if corrupt_swing is not None:
            leg = corrupt_swing
            if s["stance"][leg] == 0.0:
                v_rel[leg] += np.array([1.5, -1.0, 0.8])  # garbage: 1.5 m/s error in the swing foot
                p_rel[leg] += np.array([0.05, 0.03, -0.04])
                if trust_corrupted:
                    contact[leg] = 1.0
        out = est.update_from_kinematics(k, t, s["quat"], gyro, accel, p_rel, v_rel, contact)
        outs.append(out)
        v_err.append(out.linear_velocity_world - traj.v)
        p_true.append(s["p"])
    return np.array(v_err), np.array(p_true), outs


def test_converges_on_a_noisy_trot():
    traj = Trot()
    est = StateEstimator()
    v_err, p_true, outs = run(est, traj, duration=3.0)
    last = v_err[-500:]  # last second
    rms = np.sqrt(np.mean(np.sum(last**2, axis=1)))
    assert rms < 0.02, f"velocity RMS error {rms:.4f} m/s"
    assert np.abs(last.mean(axis=0)).max() < 0.01  # no bias
    # Height is observable (stance feet on the ground): within 1 cm.
    z_err = np.array([o.position[2] for o in outs[-500:]]) - p_true[-500:, 2]
    assert np.abs(z_err).max() < 0.01
    # x, y are only dead-reckoned, but the feet pin them: drift under 5 cm in 3 s.
    assert np.linalg.norm(outs[-1].position[:2] - p_true[-1, :2]) < 0.05
    # Body-frame velocity is R^T v_world.
    o = outs[-1]
    R = Rotation.from_quat([*o.quaternion[1:], o.quaternion[0]]).as_matrix()
    np.testing.assert_allclose(o.linear_velocity_body, R.T @ o.linear_velocity_world, atol=1e-12)


def test_noise_free_trot_is_tracked_closely():
    traj = Trot(v=(0.8, 0.2, 0.0), yaw_rate=-0.5)
    est = StateEstimator()
    v_err, _, _ = run(est, traj, duration=2.0, noise=False)
    assert np.abs(v_err[-250:]).max() < 0.01


@pytest.mark.parametrize("blend", [True, False])
def test_corrupted_swing_foot_does_not_corrupt_velocity(blend):
    traj = Trot()
    est = StateEstimator(KalmanConfig(blend_swing_measurements=blend))
    v_err, _, _ = run(est, traj, duration=3.0, corrupt_swing=1)
    last = v_err[-500:]
    rms = np.sqrt(np.mean(np.sum(last**2, axis=1)))
    assert rms < 0.02, f"velocity RMS error {rms:.4f} m/s with a corrupted swing foot"


def test_corrupted_foot_does_corrupt_if_trusted():
    """Control for the test above: the same garbage with full trust is clearly visible."""
    traj = Trot()
    est = StateEstimator()
    v_err, _, _ = run(est, traj, duration=3.0, corrupt_swing=1, trust_corrupted=True)
    rms = np.sqrt(np.mean(np.sum(v_err[-500:] ** 2, axis=1)))
    assert rms > 0.1


def test_initialisation_from_kinematics_and_outputs():
    est = StateEstimator(KalmanConfig(initial_xy=(1.0, -2.0)))
    q = DEFAULT_JOINT_POSITIONS
    low = LowStateData(
        tick=5,
        stamp=0.01,
        q=q,
        dq=np.zeros(12),
        quaternion=[1.0, 0.0, 0.0, 0.0],
        gyroscope=[0.0, 0.0, 0.2],
        accelerometer=[0.0, 0.0, 9.81],
        foot_force=[40.0] * 4,
    )
    out = est.update(low)
    assert isinstance(out, EstimatedStateData)
    # Default pose: foot centres 0.213 (cos 0.8 + cos 0.7) below the thigh axis -> base at 0.333 m.
    expected_h = 0.213 * (np.cos(0.8) + np.cos(0.7)) + FOOT_RADIUS
    assert out.position == pytest.approx([1.0, -2.0, expected_h], abs=1e-9)
    assert out.base_height == pytest.approx(expected_h, abs=1e-9)
    np.testing.assert_allclose(out.foot_positions_world[:, 2], FOOT_RADIUS, atol=1e-12)
    np.testing.assert_allclose(out.linear_velocity_world, 0.0)
    np.testing.assert_allclose(out.angular_velocity_world, [0.0, 0.0, 0.2])
    np.testing.assert_allclose(out.projected_gravity, [0.0, 0.0, -1.0])
    np.testing.assert_allclose(out.contact_probability, 1.0)
    assert out.covariance_diagonal.shape == (18,)
    assert (out.tick, out.stamp, out.time) == (5, 0.01, 0.01)
    # The measured joint angles pass through (the CCMPC reads them from the estimate), as a copy.
    np.testing.assert_array_equal(out.joint_positions, q)
    assert out.joint_positions is not q
    # Standing still for 0.5 s (not rotating: rigid feet and a turning base would disagree).
    low.gyroscope = [0.0, 0.0, 0.0]
    for k in range(6, 256):
        low.tick, low.stamp = k, k * CONTROL_DT
        out = est.update(low)
    assert np.abs(out.linear_velocity_world).max() < 1e-9
    assert out.position == pytest.approx([1.0, -2.0, expected_h], abs=1e-6)


def test_lying_pose_gives_a_low_base_height():
    est = StateEstimator()
    low = LowStateData(0, 0.0, LYING_JOINT_POSITIONS, np.zeros(12), [1, 0, 0, 0], [0, 0, 0], [0, 0, 9.81], [20.0] * 4)
    out = est.update(low)
    assert out.base_height < 0.12


def test_missed_ticks_use_the_elapsed_time():
    """An acceleration over a 5-tick gap integrates over 5 ticks (dt = 0.01 s)."""
    cfg = KalmanConfig(measurement_noise_foot_velocity=1e6, swing_noise_factor=0.0)
    est = StateEstimator(cfg, ContactConfig(use_foot_force=False, use_schedule=False))
    q = DEFAULT_JOINT_POSITIONS
    quat = [1.0, 0.0, 0.0, 0.0]
    low = LowStateData(0, 0.0, q, np.zeros(12), quat, [0.0] * 3, [1.0, 0.0, 9.81], None)
    est.update(low)
    low.tick, low.stamp = 5, 0.01
    out = est.update(low)
    # v_x += 1 m/s^2 * 0.01 s, barely pulled back by the (here almost uninformative) measurements.
    assert out.linear_velocity_world[0] == pytest.approx(0.01, rel=0.05)


def test_divergence_reinitialises():
    est = StateEstimator()
    low = LowStateData(0, 0.0, DEFAULT_JOINT_POSITIONS, np.zeros(12), [1, 0, 0, 0], [0, 0, 0], [0, 0, 9.81], [40.0] * 4)
    est.update(low)
    est.filter.kf.P[0, 0] = np.nan
    low.tick = 1
    est.update(low)
    assert est.diverged
    low.tick = 2
    out = est.update(low)
    assert not est.diverged and est.divergence_count == 1
    assert np.isfinite(out.covariance_diagonal).all()


class RollingTrot(Trot):
    """``Trot`` with sphere feet that roll: a stance calf turns at the world angular velocity
    ``OMEGA_FOOT``, so its foot centre moves at ``OMEGA_FOOT x (r z)`` (no slip at the contact
    point); ``sample`` adds each calf's angular velocity relative to the base (base frame)."""

    OMEGA_FOOT = np.array([0.3, 2.5, 0.0])  # rad/s; 2.5 rad/s pitch ~ the Go2 trot at 0.5 m/s

    def __init__(self, **kw):
        super().__init__(**kw)
        # omega x (0, 0, r) = r (omega_y, -omega_x, 0) = (0.055, -0.0066, 0) m/s
        self.u = np.cross(self.OMEGA_FOOT, [0.0, 0.0, FOOT_RADIUS])

    def foot(self, leg, t):
        shift = 0.0 if PAIR_A[leg] else STANCE
        tau = t - shift
        k = int(np.floor(tau / (2 * STANCE)))
        local = tau - k * 2 * STANCE
        if local < STANCE:
            return self._touchdown(leg, k) + local * self.u, True, local / STANCE
        s = (local - STANCE) / STANCE
        a, b = self._touchdown(leg, k) + STANCE * self.u, self._touchdown(leg, k + 1)
        pos = (1 - s) * a + s * b
        pos[2] += 0.06 * np.sin(np.pi * s)
        return pos, False, s

    def sample(self, t, h=1e-5):
        out = super().sample(t, h)
        R, omega_b = out["R"], out["omega_body"]
        out["omega_rel"] = np.zeros((4, 3))
        for leg in np.flatnonzero(out["stance"]):
            out["v_rel"][leg] = R.T @ (self.u - self.v) - np.cross(omega_b, out["p_rel"][leg])
            out["omega_rel"][leg] = R.T @ self.OMEGA_FOOT - omega_b
        return out


@pytest.mark.parametrize("rolling", [True, False])
def test_rolling_feet_are_modelled(rolling):
    """A rolling stance foot's centre moves forward at r omega_y = 5.5 cm/s: with the rolling
    model the velocity and position are exact; as point feet the velocity is under-estimated
    by about that much and x drifts."""
    traj = RollingTrot(v=(0.5, 0.0, 0.0), yaw_rate=0.0)
    est = StateEstimator()
    v_err, p_err = [], []
    for k in range(int(round(2.0 / CONTROL_DT))):
        t = k * CONTROL_DT
        s = traj.sample(t)
        contact = contact_probability(s["stance"], 60.0 * s["stance"], s["phase"], est.contact_config)
        out = est.update_from_kinematics(k, t, s["quat"], s["omega_body"], s["accel"], s["p_rel"], s["v_rel"],
                                         contact, s["omega_rel"] if rolling else None)
        v_err.append(out.linear_velocity_world - traj.v)
        p_err.append(out.position - s["p"])
    assert np.isnan(out.joint_positions).all()  # none given: unknown, not zeros
    # Last second (the filter starts at rest, 0.5 m/s off: a fixed position offset remains).
    v_err, drift = np.array(v_err[-500:]), p_err[-1] - p_err[-500]
    if rolling:
        assert np.abs(v_err).max() < 1e-3
        assert np.abs(drift).max() < 1e-3
    else:
        assert v_err[:, 0].mean() < -0.03  # ~ -0.055 m/s where the stance feet are trusted
        assert drift[0] < -0.02  # and x falls behind (~4 cm/s)


def test_update_passes_the_calf_angular_velocities():
    """``update`` (from a LowState) feeds the calves' angular velocities from q, dq to the
    rolling model; with ``rolling_feet`` off it treats the feet as points."""
    from go2_common.leg_kinematics import calf_angular_velocities_base

    q = DEFAULT_JOINT_POSITIONS.copy()
    dq = np.tile([0.2, 1.5, 0.5], 4)
    lows = [LowStateData(k, k * CONTROL_DT, q, dq if k else np.zeros(12), [1, 0, 0, 0], [0, 0, 0.1],
                         [0, 0, 9.81], [60.0] * 4) for k in range(2)]
    p_rel, v_rel = foot_kinematics_base(q, dq)
    for rolling in (True, False):
        a = StateEstimator(KalmanConfig(rolling_feet=rolling))
        b = StateEstimator(KalmanConfig(rolling_feet=rolling))
        for low in lows:
            out_a = a.update(low)
            contact = out_a.contact_probability
            w = calf_angular_velocities_base(low.q, low.dq) if rolling else None
            out_b = b.update_from_kinematics(low.tick, low.stamp, low.quaternion, low.gyroscope,
                                             low.accelerometer, *foot_kinematics_base(low.q, low.dq),
                                             contact, w)
        np.testing.assert_array_equal(out_a.linear_velocity_world, out_b.linear_velocity_world)
        if rolling:
            rolled = out_a.linear_velocity_world
        else:
            assert not np.allclose(rolled, out_a.linear_velocity_world, atol=1e-4)
