"""Trial metrics and report aggregation (go2_bringup.experiments) on hand-made series."""

from __future__ import annotations

import math

import numpy as np
import pytest

from go2_bringup.experiments import analysis as A
from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import report as R


def test_projected_gravity_of_a_roll_is_minus_sin_and_cos():
    a = math.radians(30.0)
    quats = np.array([[1.0, 0.0, 0.0, 0.0], [math.cos(a / 2), math.sin(a / 2), 0.0, 0.0]])
    g = A.projected_gravity(quats)
    np.testing.assert_allclose(g[0], [0.0, 0.0, -1.0], atol=1e-12)
    # R_x(a)^T (0, 0, -1) = (0, -sin a, -cos a)
    np.testing.assert_allclose(g[1], [0.0, -math.sin(a), -math.cos(a)], atol=1e-12)


def _series(n: int = 11) -> A.TrialSeries:
    t = np.linspace(0.0, 1.0, n)
    pos = np.zeros((n, 3))
    pos[:, 0] = 0.5 * t  # walks 0.5 m/s along x
    quat = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    tau = np.zeros((n, 12))
    tau[:, list(A.CALF_JOINTS)] = [-2.0, 4.0, -6.0, 8.0]  # |.| mean per calf; overall mean 5
    z = np.zeros((n, 12))
    return A.TrialSeries(truth_t=t, position=pos, quaternion=quat, v_body=np.zeros((n, 3)),
                         w_body=np.zeros((n, 3)), mpc_t=t, tau_ff=tau, q_ref=z, mpc_contact=np.ones((n, 4)),
                         low_t=t, q=z, foot_force=np.zeros((n, 4)), action_t=t, action=z)


def test_series_metrics_over_the_window():
    m = A.series_metrics(_series(), 0.2, 0.8)
    # samples t = 0.2 ... 0.7 (0.8 excluded): x from 0.10 to 0.35
    assert m["distance_x_m"] == pytest.approx(0.25)
    assert m["calf_tau_ff_nm"] == pytest.approx([2.0, 4.0, 6.0, 8.0])
    assert m["calf_tau_ff_mean_nm"] == pytest.approx(5.0)
    assert m["gravity_xy_mean"] == pytest.approx([0.0, 0.0])
    assert m["tilt_deg_mean"] == pytest.approx(0.0)


def test_series_round_trips_through_npz(tmp_path):
    s = _series()
    s.save(tmp_path / "s.npz")
    back = A.TrialSeries.load(tmp_path / "s.npz")
    np.testing.assert_allclose(back.position, s.position, atol=1e-7)
    np.testing.assert_array_equal(back.truth_t, s.truth_t)


def test_trial_metrics_of_a_push_run():
    spec = P.chains_for("push", ["ours"], 1, 0, P.ProtocolSettings(push_max_n=20.0))[0][0][0]
    summary = {"fell": True, "fall_time_s": 14.0, "locomotion_start_s": 2.5, "rmse_vx": 0.3,
               "rmse_vy": 0.4, "rmse_wz": 0.1, "duration_s": 15.0}
    rec = A.trial_metrics(spec, summary, None)
    assert rec["max_force_no_fall_n"] == 15.0
    assert rec["max_force_n"] is None  # the walking criterion needs the trial's path (bag)
    assert rec["push_frame"] == "body"
    assert rec["planar_rmse"] == pytest.approx(0.5)  # hypot(0.3, 0.4)


def test_a_dragged_robot_holds_no_level_under_the_walking_criterion():
    """Walks 0.5 m/s until 7.5 s, then is pushed backwards at 0.3 m/s without falling:
    the paper's criterion holds every level, the walking criterion only the first."""
    spec = P.chains_for("push", ["ours"], 1, 0, P.ProtocolSettings(push_max_n=20.0))[1][0][0]
    t = np.arange(0.0, 17.5, 0.01)
    speed = np.where(t < 7.5, 0.5, -0.3)
    pos = np.zeros((t.size, 3))
    pos[1:, 0] = np.cumsum(np.diff(t) * speed[:-1])
    series = _series(t.size)
    series.truth_t, series.position = t, pos
    summary = {"fell": False, "fall_time_s": None, "locomotion_start_s": 2.5, "rmse_vx": 0.3,
               "rmse_vy": 0.0, "rmse_wz": 0.0, "duration_s": 17.5}
    rec = A.trial_metrics(spec, summary, series)
    assert rec["max_force_no_fall_n"] == 20.0
    assert rec["max_force_n"] == 10.0


def test_yaw_of_quaternions():
    a = math.radians(70.0)
    quats = np.array([[math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)], [1.0, 0.0, 0.0, 0.0]])
    np.testing.assert_allclose(A.yaw_of(quats), [a, 0.0], atol=1e-12)


def _rec(exp, controller, condition, level, trial, fell, **extra):
    spec = {"experiment": exp, "controller": controller, "condition": condition, "level": level,
            "trial": trial, "seed": trial, "cmd_vel": [0.5, 0.0, 0.0],
            "duration_s": 12.5, "scenario": ["flat"]}
    return {"trial_id": f"{exp}/{controller}/{condition}_{level}/trial{trial:02d}", "spec": spec,
            "status": "ok", "fell": fell, "rmse_vx": extra.pop("rmse_vx", 0.1), "rmse_vy": 0.05,
            "progress_m": extra.pop("progress_m", 4.0), "heading_drift_deg": 0.0, **extra}


def test_hardest_terrain_level_stops_at_the_first_failure():
    recs = [_rec("terrain", "ours", "uneven", 0.03, 0, False, progress_m=4.0),
            _rec("terrain", "ours", "uneven", 0.04, 0, False, progress_m=1.0),  # stuck: fails
            _rec("terrain", "ours", "uneven", 0.05, 0, False, progress_m=4.0),  # never counted
            _rec("terrain", "ours", "uneven", 0.03, 1, True, progress_m=0.5)]
    assert R.hardest_levels(recs, "uneven") == {("ours", 0): 0.03, ("ours", 1): None}
    # A chain cut by a run that failed to run has no known level.
    broken = [_rec("terrain", "ours", "uneven", 0.03, 2, False, progress_m=4.0),
              {**_rec("terrain", "ours", "uneven", 0.04, 2, False), "status": "error"}]
    assert R.hardest_levels(broken, "uneven") == {}
    row = R.terrain_rows(recs)[0]
    assert row["uneven"] == pytest.approx((0.015, 0.015))  # levels 0.03 and 0 (none)
    assert row["uneven_min"] == 0.0


def test_payload_rows_success_rate_and_rmse_of_successes_only():
    recs = [_rec("payload", "ours", "payload", 5.0, 0, False, rmse_vx=0.02, calf_tau_ff_mean_nm=7.0),
            _rec("payload", "ours", "payload", 5.0, 1, False, rmse_vx=0.04, calf_tau_ff_mean_nm=9.0),
            _rec("payload", "ours", "payload", 5.0, 2, True, rmse_vx=0.90, calf_tau_ff_mean_nm=8.0),
            {**_rec("payload", "ours", "payload", 5.0, 3, True), "status": "error", "error": "boom"}]
    (row,) = R.payload_rows(recs)
    # 2 of the 3 trials that ran succeeded; the one that failed to run is no result.
    assert row["success_rate"] == pytest.approx(2 / 3) and row["errors"] == 1 and row["trials"] == 3
    assert row["rmse_vx"] == pytest.approx((0.03, 0.01))
    assert row["calf_tau_ff"] == pytest.approx((8.0, math.sqrt(2.0 / 3.0)))
    table = R.markdown_table("payload", recs)
    assert "| Ours | 5 kg | 3 | 0.7 | 0.03 ± 0.01 | 8.0 ± 0.8 |" in table
    assert "failed to run" in table and "boom" in table


def test_mean_std_ignores_missing_values():
    assert R.mean_std([1.0, None, 3.0, float("nan")]) == (2.0, 1.0)
    assert R.mean_std([None]) is None
    assert R.fmt(None) == "/"


def test_tracking_rows_count_the_trials_that_ran():
    recs = [_rec("tracking", "ours", "flat", None, 0, False, rmse_vx=0.050, rmse_vy=0.06, rmse_wz=0.10),
            _rec("tracking", "ours", "flat", None, 1, False, rmse_vx=0.054, rmse_vy=0.06, rmse_wz=0.10),
            {**_rec("tracking", "ours", "flat", None, 2, False), "status": "error", "error": "stalled"}]
    (row,) = R.tracking_rows(recs)
    assert row["trials"] == 2 and row["errors"] == 1 and row["falls"] == 0
    # mean 0.052, population std 0.002, shown with three digits
    assert "| Ours | 2 | 0 | 0.052 ± 0.002 |" in R.markdown_table("tracking", recs)


def test_report_states_the_criteria_and_the_draws(tmp_path):
    from go2_bringup.experiments import paper

    text = paper.write_report(tmp_path).read_text()
    assert "## How trials are judged" in text
    assert "at least 50% of the command" in text and "±30°" in text
    assert "ground friction U(0.6, 1)" in text and "motor strength U(0.9, 1.1)" in text
    assert "`push_frame` = `body`" in text


def test_the_sim_to_real_table_takes_its_pybullet_column_from_the_pybullet_trials(tmp_path):
    import json

    from go2_bringup.experiments import paper

    for out, rmse in ((tmp_path, 0.020), (tmp_path / paper.PYBULLET_SUBDIR, 0.031)):
        for trial in (0, 1):
            rec = _rec("tracking", "ours", "flat", None, trial, False, rmse_vx=rmse + 0.002 * trial, rmse_wz=0.1)
            path = out / "trials" / "tracking" / "ours" / "flat" / f"trial{trial:02d}.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(json.dumps(rec))
    table = paper.sim_to_real_table(tmp_path)
    header, _, *rows = table.splitlines()
    assert "Full ROS stack (PyBullet, ours)" in header
    ours = next(r for r in rows if r.startswith("| Ours |")).split(" | ")
    # Mean ± population std of each engine's two trials: 0.021 ± 0.001 and 0.032 ± 0.001.
    assert ours[2] == "0.021 ± 0.001" and ours[3] == "0.032 ± 0.001"
    assert next(r for r in rows if r.startswith("| Baseline |")).split(" | ")[3] == "/"
