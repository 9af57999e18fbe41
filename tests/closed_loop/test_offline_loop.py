"""Fast closed-loop regression: the whole mpc_pd stack in one process (``run_offline``).

Same parts and timing as the lockstep ROS pipeline (``go2_bringup.offline_loop``),
~2x faster than real time and without DDS.  The Go2 stands up from lying, then
trots at 0.5 m/s on flat ground; the figures are measured against the
simulator's ground truth from 1 s after locomotion starts (as the bringup
summary does) and asserted with margins over what this stack gives:

=====================================  ==========  ============  ==============
figure                                  measured    asserted      target
=====================================  ==========  ============  ==============
forward velocity RMSE (body vx)         0.026 m/s   < 0.06        <= 0.10
mean forward velocity                   0.491 m/s   0.5 +- 0.04   "close"
lateral velocity RMSE (body vy)         0.020 m/s   < 0.06
base height (MPC desired 0.30 m)        0.297 m     > 0.285
estimator velocity RMSE (world)         0.016 m/s   < 0.035       <= 0.05
estimator height error, mean / max      1.9 / 2 mm  < 6 / 8 mm    <= 10 mm
estimator xy drift / distance           0.45 %      < 1.5 %       <= 2 %
10 kg payload from t = 3 s: height      0.255 m     > 0.235
10 kg payload: mean forward velocity    0.47 m/s    > 0.40
=====================================  ==========  ============  ==============

(Before the fixes of the mpc_pd LLC -- dq = dq_ref and joint-damping
compensation -- and the rolling-foot estimator the same run gave vx RMSE 0.14,
mean 0.63 m/s, vy RMSE 0.16, height 0.275 m, estimator RMSE 0.065 m/s and
6.6 % xy drift.)
"""

from __future__ import annotations

import numpy as np
import pytest

from go2_bringup.offline_loop import LoopResult, run_offline

pytestmark = pytest.mark.closed_loop

COMMAND = (0.5, 0.0, 0.0)
SETTLE_S = 1.0  #: figures from this long after locomotion starts


def _window(result: LoopResult) -> np.ndarray:
    assert result.locomotion_start_s is not None, "never reached locomotion"
    return result.t >= result.locomotion_start_s + SETTLE_S


def _no_fall(result: LoopResult) -> None:
    after = result.t >= result.locomotion_start_s
    assert result.states[-1] == "LOCOMOTION", result.states[-1]
    assert result.base_position[after, 2].min() > 0.2


@pytest.fixture(scope="module")
def trot() -> LoopResult:
    return run_offline(10.0, COMMAND, "flat")


@pytest.fixture(scope="module")
def payload_trot() -> LoopResult:
    return run_offline(8.0, COMMAND, "payload:kg=10,t=3")


def test_trots_at_the_commanded_velocity(trot):
    assert trot.locomotion_start_s < 3.0
    _no_fall(trot)
    assert trot.mpc_fallbacks == 0
    m = _window(trot)
    v = trot.base_velocity_body[m]
    rmse_vx = float(np.sqrt(np.mean((v[:, 0] - COMMAND[0]) ** 2)))
    rmse_vy = float(np.sqrt(np.mean((v[:, 1] - COMMAND[1]) ** 2)))
    assert rmse_vx < 0.06, rmse_vx
    assert abs(float(v[:, 0].mean()) - COMMAND[0]) < 0.04, v[:, 0].mean()
    assert rmse_vy < 0.06, rmse_vy
    # No creeping speed-up: the last 2 s average like the first 2 s of the window.
    t = trot.t[m]
    first, last = v[t < t[0] + 2.0, 0].mean(), v[t > t[-1] - 2.0, 0].mean()
    assert abs(last - first) < 0.03
    height = float(trot.base_position[m, 2].mean())
    assert height > 0.285, height


def test_estimator_accuracy_while_trotting(trot):
    after = trot.t >= trot.locomotion_start_s
    m = _window(trot)
    v_err = trot.estimate_velocity_world[after] - trot.truth_velocity_world[after]
    rmse = float(np.sqrt(np.mean(np.sum(v_err**2, axis=1))))
    assert rmse < 0.035, rmse
    z_err = trot.estimate_position[m, 2] - trot.base_position[m, 2]
    assert abs(float(z_err.mean())) < 0.006 and float(np.abs(z_err).max()) < 0.008
    # xy drift over the trot relative to the distance travelled.
    i0 = int(np.flatnonzero(after)[0])
    err_xy = trot.estimate_position[:, :2] - trot.base_position[:, :2]
    drift = float(np.linalg.norm(err_xy[-1] - err_xy[i0]))
    distance = float(np.sum(np.linalg.norm(np.diff(trot.base_position[i0:, :2], axis=0), axis=1)))
    assert distance > 3.0
    assert drift / distance < 0.015, (drift, distance)


def test_trots_with_a_10kg_payload_attached_after_stand_up(payload_trot):
    r = payload_trot
    assert r.locomotion_start_s < 3.0
    _no_fall(r)
    m = _window(r) & (r.t >= 4.0)  # payload on at 3 s; 1 s to settle
    height = float(r.base_position[m, 2].mean())
    assert height > 0.235, height  # the MPC's model does not know the payload: it sags
    assert float(r.base_velocity_body[m, 0].mean()) > 0.40
