"""Run metrics of bringup (go2_bringup.summary) against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from go2_bringup.summary import (RunRecord, command_series, describe, estimator_rmse, fall_time,
                                 safety_stop, summarize, velocity_rmse)


def test_fall_time_is_the_first_low_or_tilted_sample():
    t = np.array([0.0, 0.1, 0.2, 0.3])
    assert fall_time(t, [0.3, 0.3, 0.3, 0.3], [0.0, 0.1, 0.2, 0.3]) is None
    assert fall_time(t, [0.3, 0.3, 0.10, 0.3], [0.0, 0.0, 0.0, 0.0]) == 0.2
    assert fall_time(t, [0.3, 0.3, 0.3, 0.3], [0.0, math.radians(61), 0.0, 0.0]) == 0.1
    # Lying at the start is not a fall: only samples from after_s on count.
    assert fall_time(t, [0.10, 0.3, 0.3, 0.10], [0.0] * 4, after_s=0.1) == 0.3
    assert fall_time(t, [0.10] * 4, [0.0] * 4, after_s=None) is None


def test_velocity_rmse_over_the_window():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    v = np.array([9.0, 0.4, 0.6, 0.4, 9.0])
    # window [1, 4): errors -0.1, 0.1, -0.1 against 0.5 -> RMSE 0.1
    assert velocity_rmse(t, v, 0.5, 1.0, 4.0) == pytest.approx(0.1)
    assert velocity_rmse(t, v, 0.5, 10.0) is None


def test_estimator_rmse_matches_stamps():
    truth = {0.0: [0, 0, 0], 0.002: [1.0, 0, 0], 0.004: [1.0, 0, 0]}
    est = {0.002: [1.0, 0.3, 0.0], 0.004: [1.0, 0.0, 0.4], 0.006: [5, 5, 5]}
    # errors 0.3 and 0.4 -> sqrt((0.09 + 0.16) / 2)
    assert estimator_rmse(truth, est, 0.0) == pytest.approx(math.sqrt(0.125))


def _level_walk(n: int, vx) -> RunRecord:
    """``n`` ground-truth samples 10 ms apart of a level robot at 0.3 m, walking along
    world x with body velocity ``vx(i)``, no rotation."""
    rec = RunRecord()
    x = 0.0
    for i in range(n):
        rec.truth_t.append(i * 0.01)
        rec.truth_height.append(0.3)
        rec.truth_tilt.append(0.0)
        rec.truth_v_body.append(np.array([vx(i), 0.0, 0.0]))
        rec.truth_w_body.append(np.zeros(3))
        rec.truth_xy.append((x, 0.0))
        rec.truth_yaw.append(0.0)
        x += 0.01 * vx(i)
    return rec


def test_summary_keys_and_values():
    rec = _level_walk(1000, lambda i: 0.45 if i % 2 else 0.55)
    rec.locomotion_start_s = 2.0
    rec.mpc_cycle_ms = (0.4, 2.0)
    rec.output_counts = {"ccmpc/output": 5000, "lowcmd": 5000, "policy/action": 500}
    s = summarize(rec, controller="mpc_pd", mode="lockstep", command=(0.5, 0.0, 0.0),
                  sim_duration_s=10.0, wall_s=20.0, bridge_stats={}, bag=None)
    for key in ("controller", "mode", "duration_s", "fell", "fall_time_s", "rmse_vx", "rmse_vy",
                "rmse_wz", "rtf", "mpc_cycle_ms_p50", "mpc_cycle_ms_p99", "mpc_rate_hz",
                "policy_rate_hz", "llc_rate_hz", "estimator_vel_rmse", "deadline_misses", "bag"):
        assert key in s
    assert s["fell"] is False and s["rtf"] == 0.5
    assert s["rmse_vx"] == pytest.approx(0.05)  # +-0.05 alternating from t = 3 s on
    assert s["mpc_rate_hz"] == 500 and s["policy_rate_hz"] == 50 and s["llc_rate_hz"] == 500
    assert s["mpc_cycle_ms_p50"] == pytest.approx(0.4)
    assert "did not fall" in describe(s)
    # Realtime takes the bridge's own factor (its clock starts before bringup sees it up);
    # lockstep keeps bringup's wall time even when the bridge reports one.
    for mode, expected in (("realtime", 0.97), ("lockstep", 0.5)):
        s = summarize(rec, controller="mpc_pd", mode=mode, command=(0.5, 0.0, 0.0),
                      sim_duration_s=10.0, wall_s=20.0, bridge_stats={"rtf": 0.97}, bag=None)
        assert s["rtf"] == expected


def test_command_series_follows_the_changes():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    series = command_series(t, (0.5, 0.0, 0.0), [(1.5, (0.8, 0.1, 0.0)), (3.0, (0.0, 0.0, 0.5))])
    assert series.tolist() == [[0.5, 0, 0], [0.5, 0, 0], [0.8, 0.1, 0], [0, 0, 0.5]]


def test_rmse_is_against_the_command_in_force():
    """A user changes /cmd_vel from 0.5 to 0.8 m/s at t = 6 s; the robot keeps 0.5 m/s.
    Window [3, 10) s (locomotion from 2 s, plus 1 s): 300 samples at 0 error, then 400 at
    0.3 m/s -> RMSE sqrt(400 * 0.09 / 700) = 0.2268 m/s (0 against the start command)."""
    rec = RunRecord()
    for i in range(1000):
        rec.truth_t.append(i * 0.01)
        rec.truth_height.append(0.3)
        rec.truth_tilt.append(0.0)
        rec.truth_v_body.append(np.array([0.5, 0.0, 0.0]))
        rec.truth_w_body.append(np.zeros(3))
    rec.locomotion_start_s = 2.0
    kwargs = dict(controller="ours", mode="lockstep", command=(0.5, 0.0, 0.0), sim_duration_s=10.0,
                  wall_s=10.0, bridge_stats={}, bag=None)
    assert summarize(rec, **kwargs)["rmse_vx"] == 0.0
    rec.command_changes.append((6.0, (0.8, 0.0, 0.0)))
    s = summarize(rec, **kwargs)
    assert s["rmse_vx"] == pytest.approx(math.sqrt(400 * 0.09 / 700))
    assert s["rmse_vy"] == 0.0 and s["command"] == [0.5, 0.0, 0.0]
    assert s["command_changes"] == [[6.0, [0.8, 0.0, 0.0]]]
    assert "The command changed 1 time(s) on /cmd_vel, last at t = 6.00 s to vx 0.8 m/s" in describe(s)


def test_deadline_report_in_percent_of_ticks():
    from go2_bringup.summary import deadline_report

    bridge = {"tick": 10000, "late_commands": 50, "overruns": 3, "lost_ticks": 160}
    estimator = {"late_mpc": 125, "late_policy": 2, "policy_fallback_ticks": 40}
    d = deadline_report("realtime", bridge, estimator)
    assert d == {"ticks": 10000, "llc_ticks": 10000, "lowcmd_late": 50, "mpc_late": 125, "policy_late": 2,
                 "policy_fallback_ticks": 40, "mpc_shifted_ticks": 0, "bridge_overruns": 3, "bridge_lost_ticks": 160,
                 "lowcmd_late_pct": 0.5, "mpc_late_pct": 1.25, "bridge_overruns_pct": 0.03}
    # The estimator's count is of the ticks up to its own last report.
    d = deadline_report("realtime", bridge, {**estimator, "ticks": 9000})
    assert d["mpc_late_pct"] == pytest.approx(100 * 125 / 9000, abs=1e-3) and d["lowcmd_late_pct"] == 0.5
    # Lockstep has no deadlines: the counters are zero whatever the nodes report.
    assert deadline_report("lockstep", bridge, estimator)["mpc_late"] == 0


def test_describe_says_when_the_llc_bridged_a_late_policy():
    rec = RunRecord()
    rec.truth_t, rec.truth_height, rec.truth_tilt = [0.0, 1.0], [0.3, 0.3], [0.0, 0.0]
    rec.truth_v_body, rec.truth_w_body = [np.zeros(3)] * 2, [np.zeros(3)] * 2
    bridge = {"tick": 10000, "late_commands": 0, "overruns": 0, "rtf": 1.0}
    for fallback in (0, 75):
        s = summarize(rec, controller="ours", mode="realtime", command=(0.5, 0.0, 0.0),
                      sim_duration_s=20.0, wall_s=20.0, bridge_stats=bridge, bag=None,
                      estimator_stats={"ticks": 10000, "late_mpc": 0, "late_policy": 8,
                                       "policy_fallback_ticks": fallback})
        said = "The policy's action came too late on 75 ticks" in describe(s)
        assert said == bool(fallback)


def test_describe_says_when_realtime_missed_too_many_deadlines():
    rec = RunRecord()
    rec.truth_t, rec.truth_height, rec.truth_tilt = [0.0, 1.0], [0.3, 0.3], [0.0, 0.0]
    rec.truth_v_body, rec.truth_w_body = [np.zeros(3)] * 2, [np.zeros(3)] * 2
    bridge = {"tick": 10000, "late_commands": 50, "overruns": 0, "rtf": 1.0}
    for late_mpc, warned in ((90, False), (150, True)):  # 0.9 % and 1.5 % of 10000 ticks
        s = summarize(rec, controller="ours", mode="realtime", command=(0.5, 0.0, 0.0),
                      sim_duration_s=20.0, wall_s=20.0, bridge_stats=bridge, bag=None,
                      estimator_stats={"ticks": 10000, "late_mpc": late_mpc, "late_policy": 0})
        text = describe(s)
        assert f"MPC output late at the LLC {late_mpc} ({late_mpc / 100:g} %)" in text
        assert ("too little CPU for realtime" in text) is warned


def test_the_llc_safety_stop_is_reported_with_its_reason():
    # As the monitor records /controller/status "STATE: reason (t=.. s)": (t, state, reason).
    states = [(0.2, "STAND_UP", "auto stand-up"),
              (2.5, "LOCOMOTION", "auto locomotion: inputs fresh"),
              (3.172, "DAMPING", "policy action stale: age 26 ticks > 25"),
              (3.5, "DAMPING", "fall detected")]
    assert safety_stop(states, 2.5) == {"t_s": 3.172, "reason": "policy action stale: age 26 ticks > 25"}
    assert safety_stop(states, 3.3) == {"t_s": 3.5, "reason": "fall detected"}
    assert safety_stop(states, None) is None and safety_stop(states[:2], 2.5) is None
    # In the summary and its text: the robot, damped at 3.17 s, is down at 3.6 s.
    rec = RunRecord()
    rec.truth_t, rec.truth_height, rec.truth_tilt = [2.5, 3.0, 3.6], [0.3, 0.3, 0.1], [0.0] * 3
    rec.truth_v_body, rec.truth_w_body = [np.zeros(3)] * 3, [np.zeros(3)] * 3
    rec.locomotion_start_s, rec.controller_states = 2.5, states
    s = summarize(rec, controller="ours", mode="realtime", command=(0.5, 0.0, 0.0),
                  sim_duration_s=4.0, wall_s=4.0, bridge_stats={}, bag=None)
    assert s["fell"] and s["fall_time_s"] == 3.6 and s["safety_stop"]["t_s"] == 3.172
    assert ("It FELL at t = 3.60 s, after the LLC's safety stop at t = 3.17 s (policy action stale: "
            "age 26 ticks > 25) damped the motors.") in describe(s)
    # Damped but still standing at the end of the run.
    rec.truth_height = [0.3] * 3
    s = summarize(rec, controller="ours", mode="realtime", command=(0.5, 0.0, 0.0),
                  sim_duration_s=4.0, wall_s=4.0, bridge_stats={}, bag=None)
    assert not s["fell"] and "did not fall in 4.0 s of sim time, but the LLC's safety stop at t = 3.17 s" in describe(s)


def test_rates_are_taken_over_the_window_the_monitor_saw():
    from go2_bringup.summary import observed_rate

    # 50 Hz actions seen from 0.40 s to 5.48 s (the subscription matched late): 255 of them.
    assert observed_rate(255, [0.40, 5.48], 5.5) == pytest.approx(50.0)
    # Without a window (or a single message) the count over the sim duration.
    assert observed_rate(255, None, 5.1) == 50.0 and observed_rate(1, [2.0, 2.0], 4.0) == 0.25
    # Messages lost inside the window still lower it: 200 over the same 5.08 s.
    assert observed_rate(200, [0.40, 5.48], 5.5) == pytest.approx(199 / 5.08, abs=0.01)


def test_describe_says_the_pacing_of_a_slowed_realtime_run():
    rec = RunRecord()
    s = summarize(rec, controller="mpc_pd", mode="realtime", command=(0.5, 0.0, 0.0),
                  sim_duration_s=10.0, wall_s=14.3, bridge_stats={"rtf": 0.6993}, bag=None)
    assert "real-time factor 0.6993 (realtime)." in describe(s)
    s["realtime_factor_target"] = 0.7
    assert "real-time factor 0.6993 (realtime, paced at 0.7x wall-clock speed)." in describe(s)


def test_drift_in_the_frame_of_the_start_heading():
    """A robot starting at yaw 90 deg (facing +y) that walks 3 m along +y and 1 m along
    -x, turning to 100 deg: 3 m progress, 1 m to its left, +10 deg drift."""
    from go2_bringup.summary import drift

    t = np.array([0.0, 1.0, 2.0, 3.0])
    xy = np.array([[5.0, 5.0], [5.0, 5.0], [4.5, 6.5], [4.0, 8.0]])
    yaw = np.radians([0.0, 90.0, 95.0, 100.0])
    d = drift(t, xy, yaw, start_s=1.0, end_s=None)
    assert d["progress_m"] == pytest.approx(3.0)
    assert d["lateral_drift_m"] == pytest.approx(1.0)
    assert d["heading_drift_deg"] == pytest.approx(10.0)
    # The window ends at the fall; the yaw is unwrapped across +-pi.
    d = drift(t, xy, np.radians([0.0, 175.0, -175.0, 0.0]), start_s=1.0, end_s=2.0)
    assert d["heading_drift_deg"] == pytest.approx(10.0)
    c, s = np.cos(np.radians(175.0)), np.sin(np.radians(175.0))
    assert d["progress_m"] == pytest.approx(c * -0.5 + s * 1.5)
    assert drift(t, xy, yaw, start_s=None, end_s=None)["progress_m"] is None
    assert drift(t, xy, yaw, start_s=2.5, end_s=2.6)["progress_m"] is None


def test_summary_reports_the_drift():
    rec = _level_walk(500, lambda i: 0.5)
    rec.locomotion_start_s = 1.0
    s = summarize(rec, controller="mpc_pd", mode="lockstep", command=(0.5, 0.0, 0.0),
                  sim_duration_s=5.0, wall_s=5.0, bridge_stats={}, bag=None)
    assert s["progress_m"] == pytest.approx(0.5 * 3.99)
    assert s["lateral_drift_m"] == pytest.approx(0.0) and s["heading_drift_deg"] == pytest.approx(0.0)
    assert f"Walked {s['progress_m']:.2f} m along the start heading, +0.00 m to its left" in describe(s)


def _lies_down_after(rec: RunRecord, t_stop: float) -> RunRecord:
    """The robot of ``rec`` sinks to 0.10 m and stops from ``t_stop`` on."""
    for i, t in enumerate(rec.truth_t):
        if t >= t_stop:
            rec.truth_height[i] = 0.10
            rec.truth_v_body[i] = np.zeros(3)
            rec.truth_xy[i] = rec.truth_xy[i - 1]
    return rec


@pytest.mark.parametrize("reason, operator", [("damp requested (service)", True),
                                              ("e-stop (service)", True),
                                              ("MPC output stale: age 30 ticks > 25", False)])
def test_an_operator_stop_ends_the_window_and_a_fault_stop_does_not(reason, operator):
    # Walks at exactly 0.5 m/s from t = 0 and is damped at t = 6 s, then lies down.
    rec = _lies_down_after(_level_walk(1000, lambda i: 0.5), 6.0)
    rec.locomotion_start_s = 2.0
    rec.controller_states = [(2.0, "LOCOMOTION", "auto locomotion"), (6.0, "DAMPING", reason)]
    s = summarize(rec, controller="mpc_pd", mode="lockstep", command=(0.5, 0.0, 0.0),
                  sim_duration_s=10.0, wall_s=20.0, bridge_stats={}, bag=None)
    assert s["safety_stop"] == {"t_s": 6.0, "reason": reason}
    if operator:
        # No fall; tracking and progress over [2, 6] s only: exact, 4 s x 0.5 m/s.
        assert s["fell"] is False and s["fall_time_s"] is None
        assert s["rmse_vx"] == pytest.approx(0.0, abs=1e-12)
        assert s["progress_m"] == pytest.approx(2.0, abs=0.006)
    else:
        assert s["fell"] is True and s["fall_time_s"] == pytest.approx(6.0)
        assert s["progress_m"] == pytest.approx(2.0, abs=0.006)  # up to the fall
