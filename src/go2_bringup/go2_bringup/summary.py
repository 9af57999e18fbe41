"""Run metrics of a bringup, computed from what the monitor recorded (ROS-free).

Everything here works on plain arrays so that it is unit-tested with
hand-computed numbers; ``go2_bringup.monitor`` fills a ``RunRecord`` from the
topics of a running stack.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from go2_common import names
from go2_common.heading import operator_requested
from go2_common.timing import TimingPolicy

#: A base whose body z axis is tilted more than this from vertical has fallen, rad.
FALL_TILT_RAD = math.radians(60.0)
#: ... or whose height above the ground is below this, m (standing: ~0.30 m).
FALL_HEIGHT_M = 0.12


@dataclasses.dataclass
class RunRecord:
    """Time series of one run; all times are sim time, s."""

    truth_t: list = dataclasses.field(default_factory=list)
    truth_height: list = dataclasses.field(default_factory=list)  #: base height above ground, m
    truth_tilt: list = dataclasses.field(default_factory=list)  #: angle of body z from vertical, rad
    truth_v_body: list = dataclasses.field(default_factory=list)  #: (3,) linear velocity, body, m/s
    truth_w_body: list = dataclasses.field(default_factory=list)  #: (3,) angular velocity, body, rad/s
    truth_xy: list = dataclasses.field(default_factory=list)  #: (2,) base position x, y, world, m
    truth_yaw: list = dataclasses.field(default_factory=list)  #: base yaw (Z-Y-X), world, rad
    truth_v_world: dict = dataclasses.field(default_factory=dict)  #: stamp -> (3,) world velocity
    estimate_v_world: dict = dataclasses.field(default_factory=dict)  #: stamp -> (3,) estimated
    #: (p50, p99) of the MPC's cycle time (state in -> tau_ff out) over the run, ms.
    mpc_cycle_ms: tuple | None = None
    mpc_fallbacks: int = 0
    #: topic (relative name: ccmpc/output, policy/action, lowcmd) -> messages published, as counted by
    #: their nodes (/diagnostics, ``go2_common.diagnostics``).
    output_counts: dict = dataclasses.field(default_factory=dict)
    #: topic -> [first, last] stamp of those messages, s (the rates are taken over that window).
    stamp_span: dict = dataclasses.field(default_factory=dict)
    locomotion_start_s: float | None = None
    controller_states: list = dataclasses.field(default_factory=list)  #: (t, state, reason)
    #: (t, (vx, vy, wz)) for each /cmd_vel that differed from the one in force (e.g. a
    #: user's ``ros2 topic pub``); t: the sim time of the newest ground truth then.
    command_changes: list = dataclasses.field(default_factory=list)


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Angle(s) wrapped to [-pi, pi), rad."""
    return (np.asarray(angle) + math.pi) % (2.0 * math.pi) - math.pi


def drift(t: np.ndarray, xy: np.ndarray, yaw: np.ndarray, start_s: float | None,
          end_s: float | None) -> dict:
    """World-frame progress of the locomotion window ``[start_s, end_s]`` (end: the fall
    or the run's end), in the frame of the heading at ``start_s``:

    * ``progress_m``: displacement along the start heading, m;
    * ``lateral_drift_m``: displacement to its left (+) or right (-), m;
    * ``heading_drift_deg``: yaw change, unwrapped over the window, deg (+: left).

    None values when the window holds fewer than two samples.
    """
    empty = {"progress_m": None, "lateral_drift_m": None, "heading_drift_deg": None}
    t = np.asarray(t, dtype=float)
    if start_s is None or t.size < 2 or len(xy) != t.size or len(yaw) != t.size:
        return empty
    mask = t >= start_s
    if end_s is not None:
        mask &= t <= end_s
    if np.count_nonzero(mask) < 2:
        return empty
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)[mask]
    yaw = np.unwrap(np.asarray(yaw, dtype=float)[mask])
    c, s = math.cos(yaw[0]), math.sin(yaw[0])
    dx, dy = xy[-1] - xy[0]
    return {"progress_m": float(c * dx + s * dy), "lateral_drift_m": float(-s * dx + c * dy),
            "heading_drift_deg": float(math.degrees(yaw[-1] - yaw[0]))}


def command_series(t: np.ndarray, initial: tuple[float, float, float],
                   changes: list) -> np.ndarray:
    """(n, 3) command in force at each sample time ``t``: ``initial``, then each change
    ``(t_change, command)`` from its time on (changes in time order)."""
    series = np.tile(np.asarray(initial, dtype=float), (len(t), 1))
    for t_change, command in changes:
        series[np.asarray(t) >= t_change] = command
    return series


def fall_time(t: np.ndarray, height: np.ndarray, tilt: np.ndarray,
              after_s: float | None = 0.0) -> float | None:
    """First time >= ``after_s`` the base is below FALL_HEIGHT_M or tilted beyond
    FALL_TILT_RAD, else None.  The robot starts lying (base ~0.12 m), so callers pass
    the start of locomotion as ``after_s``; None means "not standing yet": no fall."""
    if after_s is None:
        return None
    fallen = ((np.asarray(height) < FALL_HEIGHT_M) | (np.asarray(tilt) > FALL_TILT_RAD)) \
        & (np.asarray(t) >= after_s)
    idx = np.flatnonzero(fallen)
    return float(np.asarray(t)[idx[0]]) if idx.size else None


def velocity_rmse(t: np.ndarray, measured: np.ndarray, command: float | np.ndarray, t_start: float,
                  t_end: float | None = None) -> float | None:
    """RMS of (measured - command) over samples with t_start <= t < t_end; None if no sample.
    ``command``: one value, or one per sample (a command that changed during the run)."""
    t = np.asarray(t)
    mask = t >= t_start
    if t_end is not None:
        mask &= t < t_end
    if not mask.any():
        return None
    if np.ndim(command):
        command = np.asarray(command)[mask]
    err = np.asarray(measured)[mask] - command
    return float(np.sqrt(np.mean(err ** 2)))


def estimator_rmse(truth: dict, estimate: dict, t_start: float) -> float | None:
    """RMS norm of the world velocity error over stamps present in both, from t_start."""
    stamps = sorted(s for s in estimate if s in truth and s >= t_start)
    if not stamps:
        return None
    err = np.array([np.asarray(estimate[s]) - np.asarray(truth[s]) for s in stamps])
    return float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))


def deadline_report(mode: str, bridge_stats: dict, estimator_stats: dict) -> dict:
    """Realtime deadline misses per loop: the LLC's /lowcmd late at the bridge, and the
    MPC output / policy action late at the LLC; ``*_pct`` are percentages of the ticks
    stepped.  Each node counts up to its last report (once per wall second, the bridge's
    also when it stops), so each percentage is taken of the ticks of its own reporter:
    the bridge's ``tick`` for lowcmd and overruns, the estimator's ``ticks`` for the MPC
    (the bridge's where the estimator sent no count)."""
    ticks = int(bridge_stats.get("tick", 0) or 0)
    llc_ticks = int(estimator_stats.get("ticks", 0) or 0) or ticks
    misses = {"ticks": ticks, "llc_ticks": llc_ticks,
              "lowcmd_late": int(bridge_stats.get("late_commands", 0) or 0),
              "mpc_late": int(estimator_stats.get("late_mpc", 0) or 0),
              "policy_late": int(estimator_stats.get("late_policy", 0) or 0),
              # ticks the LLC held the MPC's q_ref because the policy's action was too old
              "policy_fallback_ticks": int(estimator_stats.get("policy_fallback_ticks", 0) or 0),
              # ticks the LLC used an MPC output older than due, shifted along its plan
              "mpc_shifted_ticks": int(estimator_stats.get("mpc_shifted_ticks", 0) or 0),
              "bridge_overruns": int(bridge_stats.get("overruns", 0) or 0),
              "bridge_lost_ticks": int(bridge_stats.get("lost_ticks", 0) or 0)}
    if not TimingPolicy(mode).counts_late:
        return {k: (v if k in ("ticks", "llc_ticks") else 0) for k, v in misses.items()}
    for key, of in (("lowcmd_late", ticks), ("mpc_late", llc_ticks), ("bridge_overruns", ticks)):
        misses[f"{key}_pct"] = round(100.0 * misses[key] / of, 3) if of else None
    return misses


def observed_rate(count: int, span: list | None, sim_duration_s: float) -> float:
    """Messages per second of sim time over the window of their stamps (like ``ros2 topic
    hz``): ``(count - 1) / (last - first stamp)``, so that a node that started answering a
    little after the others does not lower its rate.  Without a window:
    ``count / sim_duration_s``."""
    if span is not None and count >= 2 and span[1] > span[0]:
        return round((count - 1) / (span[1] - span[0]), 2)
    return round(count / max(sim_duration_s, 1e-9), 2)


def _rtf(mode: str, sim_duration_s: float, wall_s: float, bridge_stats: dict) -> float | None:
    """Sim time / wall time.  Realtime: the bridge's own figure (its clock runs from its
    start, a little before bringup sees it up, so bringup's wall time would come out short
    and the factor above 1); lockstep, or without a bridge report: bringup's wall time."""
    bridge_rtf = bridge_stats.get("rtf")
    if TimingPolicy(mode).paced_by_wall_clock and isinstance(bridge_rtf, (int, float)) and bridge_rtf > 0:
        return round(float(bridge_rtf), 4)
    return round(sim_duration_s / wall_s, 4) if wall_s > 0 else None


#: The state of the LLC's safety stop (``state_estimator_node.safety``): motors damped.
SAFETY_STOP_STATE = "DAMPING"


def safety_stop(states: list, after_s: float | None) -> dict | None:
    """The first transition to the LLC's safety stop at or after ``after_s`` (the start
    of locomotion) in ``states`` ((sim time, state, reason) as the monitor records them
    from /controller/status): ``{"t_s": ..., "reason": ...}``, or None."""
    if after_s is None:
        return None
    for t, state, reason in states:
        if state == SAFETY_STOP_STATE and t >= after_s:
            return {"t_s": t, "reason": reason}
    return None


def summarize(record: RunRecord, *, controller: str, mode: str, command: tuple[float, float, float],
              sim_duration_s: float, wall_s: float, bridge_stats: dict, bag: str | None,
              estimator_stats: dict | None = None) -> dict:
    """The JSON summary of a run (keys fixed; None where a figure is not available)."""
    t = np.asarray(record.truth_t)
    start = record.locomotion_start_s
    stop = safety_stop(record.controller_states, start)
    # A stop the operator asked for (damp, e-stop) ends the run's window: the robot lying
    # down after it is no fall, and no part of its velocity tracking.  A stop for a fault
    # does not: where the robot then drops, that is a fall of the controller.
    window_end = stop["t_s"] if stop is not None and operator_requested(stop["reason"]) else None
    fell_at = fall_time(t, record.truth_height, record.truth_tilt, start) if t.size else None
    if fell_at is not None and window_end is not None and fell_at >= window_end:
        fell_at = None
    window_end = fell_at if fell_at is not None else window_end
    v = np.asarray(record.truth_v_body).reshape(-1, 3)
    w = np.asarray(record.truth_w_body).reshape(-1, 3)
    # Against the command in force at each sample where it changed during the run.
    commands = command_series(t, command, record.command_changes).T if record.command_changes else command
    rmse = {}
    for key, series, cmd in (("rmse_vx", v[:, 0] if v.size else v, commands[0]),
                             ("rmse_vy", v[:, 1] if v.size else v, commands[1]),
                             ("rmse_wz", w[:, 2] if w.size else w, commands[2])):
        rmse[key] = (None if start is None or not t.size
                     else velocity_rmse(t, series, cmd, start + 1.0, window_end))
    cycle = record.mpc_cycle_ms
    counts = record.output_counts
    sim_t = max(sim_duration_s, 1e-9)
    return {
        "controller": controller,
        "mode": mode,
        "command": list(command),
        "command_changes": [[t_change, list(cmd)] for t_change, cmd in record.command_changes],
        "duration_s": round(sim_duration_s, 4),
        "wall_s": round(wall_s, 3),
        "fell": fell_at is not None,
        "fall_time_s": fell_at,
        "locomotion_start_s": start,
        "safety_stop": stop,
        **rmse,
        **drift(t, record.truth_xy, record.truth_yaw, start, window_end),
        "rtf": _rtf(mode, sim_duration_s, wall_s, bridge_stats),
        "mpc_cycle_ms_p50": cycle[0] if cycle else None,
        "mpc_cycle_ms_p99": cycle[1] if cycle else None,
        **{key: observed_rate(counts.get(topic, 0), record.stamp_span.get(topic), sim_t)
           for key, topic in (("mpc_rate_hz", names.MPC_OUTPUT), ("policy_rate_hz", names.POLICY_ACTION),
                              ("llc_rate_hz", names.LOWCMD))},
        "mpc_fallbacks": record.mpc_fallbacks,
        "estimator_vel_rmse": estimator_rmse(record.truth_v_world, record.estimate_v_world,
                                             (start or 0.0)),
        "deadline_misses": (int(bridge_stats.get("late_commands", 0)) if TimingPolicy(mode).counts_late else 0),
        "deadline_misses_detail": deadline_report(mode, bridge_stats, estimator_stats or {}),
        "bridge": bridge_stats,
        "controller_states": record.controller_states,
        "bag": bag,
    }


#: Realtime: the share of LLC or MPC deadlines a run may miss before bringup says so.
REALTIME_MISS_TARGET_PCT = 1.0


def describe(summary: dict) -> str:
    """A few sentences saying what happened, for the terminal."""
    lines = []
    cmd = summary["command"]
    if summary.get("pose_source") == "estimator":
        lines.append("Figures from the state estimator (the robot has no ground truth): velocities, "
                     "progress, drift and falls are as the robot estimated them; times from the first "
                     "estimate, s.")
    if summary["locomotion_start_s"] is None:
        lines.append("The controller never reached locomotion (see the controller state log above).")
    else:
        lines.append(f"The Go2 stood up and started locomotion at t = {summary['locomotion_start_s']:.2f} s "
                     f"(command vx {cmd[0]:g} m/s, vy {cmd[1]:g} m/s, wz {cmd[2]:g} rad/s).")
    stop = summary.get("safety_stop")
    stopped = (f"the LLC's safety stop at t = {stop['t_s']:.2f} s ({stop['reason']}) damped the motors"
               if stop else "")
    if summary["fell"]:
        lines.append(f"It FELL at t = {summary['fall_time_s']:.2f} s"
                     + (f", after {stopped}." if stop and stop["t_s"] <= summary["fall_time_s"] else "."))
    else:
        clock = "of run time" if summary.get("pose_source") == "estimator" else "of sim time"
        lines.append(f"It did not fall in {summary['duration_s']:.1f} s {clock}"
                     + (f", but {stopped}." if stop else "."))
    changes = summary.get("command_changes") or []
    if changes:
        t_last, (vx, vy, wz) = changes[-1]
        lines.append(f"The command changed {len(changes)} time(s) on /cmd_vel, last at t = {t_last:.2f} s to "
                     f"vx {vx:g} m/s, vy {vy:g} m/s, wz {wz:g} rad/s; the RMSEs are against the command "
                     "in force at each sample.")
    if summary["rmse_vx"] is not None:
        lines.append(f"Velocity tracking RMSE: vx {summary['rmse_vx']:.3f} m/s, vy {summary['rmse_vy']:.3f} m/s, "
                     f"wz {summary['rmse_wz']:.3f} rad/s.")
    if summary.get("progress_m") is not None:
        lines.append(f"Walked {summary['progress_m']:.2f} m along the start heading, "
                     f"{summary['lateral_drift_m']:+.2f} m to its left, heading drift "
                     f"{summary['heading_drift_deg']:+.1f} deg.")
    if summary["estimator_vel_rmse"] is not None:
        lines.append(f"Estimator velocity RMSE: {summary['estimator_vel_rmse']:.3f} m/s.")
    p50 = summary["mpc_cycle_ms_p50"]
    lines.append(f"Rates: MPC {summary['mpc_rate_hz']:.0f} Hz"
                 + (f" (cycle p50 {p50:.2f} ms, p99 {summary['mpc_cycle_ms_p99']:.2f} ms)" if p50 is not None else "")
                 + f", policy {summary['policy_rate_hz']:.0f} Hz, LLC {summary['llc_rate_hz']:.0f} Hz; "
                 f"real-time factor {summary['rtf']} ({summary['mode']}"
                 + (f", paced at {pace:g}x wall-clock speed" if (pace := summary.get("realtime_factor_target"))
                    not in (None, 1.0) else "") + ").")
    d = summary.get("deadline_misses_detail") or {}
    if TimingPolicy(summary["mode"]).counts_late and d.get("ticks"):
        lines.append(f"Deadline misses over {d['ticks']} ticks: LLC /lowcmd late {d['lowcmd_late']} "
                     f"({d['lowcmd_late_pct']} %), MPC output late at the LLC {d['mpc_late']} "
                     f"({d['mpc_late_pct']} %), policy action late {d['policy_late']}, "
                     f"bridge overruns {d['bridge_overruns']}"
                     + (f", wall time lost by the bridge {d['bridge_lost_ticks']} ticks" if d.get("bridge_lost_ticks") else "")
                     + ".")
        if d.get("policy_fallback_ticks"):
            lines.append(f"The policy's action came too late on {d['policy_fallback_ticks']} ticks: the LLC held "
                         "the MPC's reference joint positions instead (safety.policy_fallback_age_ticks).")
        worst = max(d.get("lowcmd_late_pct") or 0.0, d.get("mpc_late_pct") or 0.0)
        if worst > REALTIME_MISS_TARGET_PCT:
            lines.append(f"That is more than the {REALTIME_MISS_TARGET_PCT:g} % of missed deadlines the stack "
                         "is meant to stay under: this machine, or what else runs on it, leaves the stack too "
                         "little CPU for realtime (see "
                         "docs/realtime.md). --realtime-factor below 1 (e.g. 0.7) "
                         "slows the simulated clock for such a machine; lockstep mode (the default) runs "
                         "the same controllers without deadlines.")
    cores = summary.get("node_cpu_cores") or {}
    if cores:
        detail = summary.get("node_cpu_detail") or {}
        # A composed process's own key ("bridge+estimator") holds its shared threads (DDS, main).
        parts = [f"{name}{' shared threads' if '+' in name else ''} {value:.2f}"
                 + (f" ({ms:.2f} ms/tick)" if (ms := detail.get(name, {})
                                                                       .get("ms_per_tick_mean")) is not None else "")
                 for name, value in cores.items()]
        lines.append(f"CPU while running, in cores: {', '.join(parts)}; {sum(cores.values()):.2f} in all.")
    if summary["bag"]:
        lines.append(f"Recorded to {summary['bag']}.")
    return "\n".join(lines)
