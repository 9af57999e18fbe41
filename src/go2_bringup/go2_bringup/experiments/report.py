"""Tables (CSV + Markdown, laid out like the paper's) and plots of experiment results.

Reads the trial records written by ``runner`` (``<out>/trials/**.json``) and the
series (``<out>/series/**.npz``); writes per experiment ``<out>/<experiment>/``
``trials.csv``, ``table.md`` and PNG plots.  The aggregation functions work on
plain lists of records and are unit-tested; plotting needs matplotlib (Agg).
"""

from __future__ import annotations

import csv
import json
import math
from collections import defaultdict
from pathlib import Path

import numpy as np

from go2_common.controllers import LABELS
from go2_bringup.experiments import analysis
from go2_bringup.experiments import protocols as P

ORDER = ("baseline", "baseline_dr", "ours", "mpc_pd")
CSV_FIELDS = ("trial_id", "experiment", "controller", "condition", "level", "trial", "seed", "status",
              "fell", "fall_time_s", "rmse_vx", "rmse_vy", "rmse_wz", "planar_rmse", "max_force_n",
              "max_force_no_fall_n", "push_frame", "progress_m", "heading_drift_deg", "lateral_drift_m",
              "walked", "no_fall",
              "distance_x_m", "calf_tau_ff_mean_nm", "gravity_x_mean", "gravity_y_mean",
              "gravity_x_std", "gravity_y_std", "tilt_deg_mean", "estimator_vel_rmse", "rtf",
              "wall_s", "ray_node_id", "error")


# ---------------------------------------------------------------- loading


def load_records(out: Path, experiment: str) -> list[dict]:
    root = out / "trials" / experiment
    records = []
    for path in sorted(root.glob("**/*.json")):
        if path.name.endswith(".summary.json"):
            continue
        try:
            records.append(json.loads(path.read_text()))
        except ValueError:
            continue
    return records


def _spec(rec: dict) -> P.TrialSpec:
    return P.TrialSpec.from_dict(rec["spec"])


def flat_row(rec: dict) -> dict:
    spec = rec["spec"]
    row = {k: spec.get(k) for k in ("experiment", "controller", "condition", "level", "trial", "seed")}
    row.update({k: rec.get(k) for k in CSV_FIELDS if k in rec})
    for i, axis in enumerate("xy"):
        if rec.get("gravity_xy_mean"):
            row[f"gravity_{axis}_mean"] = rec["gravity_xy_mean"][i]
            row[f"gravity_{axis}_std"] = rec["gravity_xy_std"][i]
    row["trial_id"], row["status"] = rec.get("trial_id"), rec.get("status")
    return row


def write_csv(records: list[dict], path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=CSV_FIELDS, extrasaction="ignore")
        w.writeheader()
        for rec in records:
            w.writerow({k: ("" if v is None else v) for k, v in flat_row(rec).items()})


# ---------------------------------------------------------------- aggregation


def mean_std(values) -> tuple[float, float] | None:
    """Mean and population std of the finite values; None when there are none."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    return (float(v.mean()), float(v.std())) if v.size else None


def fmt(ms: tuple[float, float] | None, digits: int = 2) -> str:
    return "/" if ms is None else f"{ms[0]:.{digits}f} ± {ms[1]:.{digits}f}"


def _controllers(records: list[dict]) -> list[str]:
    present = {r["spec"]["controller"] for r in records}
    return [c for c in ORDER if c in present] + sorted(present - set(ORDER))


def _ok(records):
    return [r for r in records if r.get("status") == "ok"]


def tracking_rows(records: list[dict]) -> list[dict]:
    rows = []
    for c in _controllers(records):
        rs = [r for r in records if r["spec"]["controller"] == c]
        ok = _ok(rs)
        rows.append({"controller": c, "trials": len(ok), "errors": len(rs) - len(ok),
                     "falls": sum(bool(r["fell"]) for r in ok),
                     "rmse_vx": mean_std(r["rmse_vx"] for r in ok),
                     "rmse_vy": mean_std(r["rmse_vy"] for r in ok),
                     "rmse_wz": mean_std(r["rmse_wz"] for r in ok)})
    return rows


def push_rows(records: list[dict]) -> list[dict]:
    rows = []
    for d in P.PUSH_DIRECTIONS:
        label = P.direction_label(d)
        for c in _controllers(records):
            rs = [r for r in records if r["spec"]["controller"] == c and r["spec"]["condition"] == label]
            if not rs:
                continue
            ok = _ok(rs)
            forces = [r.get("max_force_n") for r in ok]
            rows.append({"direction": d, "controller": c, "trials": len(ok), "errors": len(rs) - len(ok),
                         "max_force": mean_std(forces),
                         "max_force_min": min((f for f in forces if f is not None), default=None),
                         "max_force_no_fall": mean_std(r.get("max_force_no_fall_n") for r in ok),
                         "rmse": mean_std(r.get("planar_rmse") for r in ok)})
    return rows


def hardest_levels(records: list[dict], condition: str) -> dict[tuple[str, int], float | None]:
    """(controller, trial) -> the hardest level traversed before the first failure
    (None: not even the first level).  A chain whose run is incomplete -- a trial
    that failed to run, before any failure of the robot -- is left out: its level
    is not known."""
    by_chain = defaultdict(list)
    for r in records:
        s = r["spec"]
        if s["condition"] == condition:
            by_chain[(s["controller"], s["trial"])].append(r)
    out = {}
    for key, rs in by_chain.items():
        best, known = None, False
        for r in sorted(rs, key=lambda r: r["spec"]["level"]):
            if r.get("status") != "ok":
                break  # unknown from here on
            if not P.trial_succeeded(_spec(r), r):
                known = True
                break
            best = r["spec"]["level"]
        else:
            known = True  # every level run and passed
        if known:
            out[key] = best
    return out


def terrain_rows(records: list[dict]) -> list[dict]:
    uneven, slope = hardest_levels(records, "uneven"), hardest_levels(records, "slope")
    rows = []
    for c in _controllers(records):
        u = [v for (cc, _), v in uneven.items() if cc == c]
        s = [v for (cc, _), v in slope.items() if cc == c]
        # None (not even the first level) counts as 0 in the mean, as "none traversed".
        rows.append({"controller": c, "trials_uneven": len(u), "trials_slope": len(s),
                     "uneven": mean_std([0.0 if v is None else v for v in u]),
                     "uneven_min": min((0.0 if v is None else v for v in u), default=None),
                     "slope": mean_std([0.0 if v is None else v for v in s]),
                     "slope_min": min((0.0 if v is None else v for v in s), default=None)})
    return rows


def payload_rows(records: list[dict]) -> list[dict]:
    """Per controller and mass: success rate, RMSE of the successful trials, calf tau_ff."""
    rows = []
    for c in _controllers(records):
        for kg in sorted({r["spec"]["level"] for r in records if r["spec"]["controller"] == c}):
            rs = [r for r in records if r["spec"]["controller"] == c and r["spec"]["level"] == kg]
            ok = _ok(rs)
            good = [r for r in ok if P.trial_succeeded(_spec(r), r)]
            rows.append({"controller": c, "kg": kg, "trials": len(ok), "errors": len(rs) - len(ok),
                         # over the trials that ran; a trial that failed to run is no result
                         "success_rate": len(good) / len(ok) if ok else None,
                         "rmse_vx": mean_std(r["rmse_vx"] for r in good),
                         "rmse_vy": mean_std(r["rmse_vy"] for r in good),
                         "calf_tau_ff": mean_std(r.get("calf_tau_ff_mean_nm") for r in ok),
                         "gravity_x": mean_std(r["gravity_xy_mean"][0] for r in good if r.get("gravity_xy_mean")),
                         "gravity_y": mean_std(r["gravity_xy_mean"][1] for r in good if r.get("gravity_xy_mean"))})
    return rows


# ---------------------------------------------------------------- markdown


def markdown_table(experiment: str, records: list[dict]) -> str:
    lines: list[str] = []
    if experiment == "tracking":
        lines += ["| Method | Trials | Falls | RMSE v_x (m/s) | RMSE v_y (m/s) | RMSE ω_z (rad/s) |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for r in tracking_rows(records):
            # Three digits: repeats differ only by sensor noise, by a few mm/s.
            lines.append(f"| {LABELS.get(r['controller'], r['controller'])} | {r['trials']} | {r['falls']} | "
                         f"{fmt(r['rmse_vx'], 3)} | {fmt(r['rmse_vy'], 3)} | {fmt(r['rmse_wz'], 3)} |")
    elif experiment == "push":
        lines += ["Forces in the robot's heading frame. *Walking*: the level's whole interval without "
                  f"a fall, at >= {P.WALKING_MIN_SPEED_FRACTION:.0%} of the commanded speed along the "
                  f"commanded direction, heading within {P.WALKING_MAX_HEADING_DEG:g} deg of the start. "
                  "*No fall*: the paper's criterion.", "",
                  "| Direction (x, y) | Method | Trials | Max. force, walking (N) | Max. force, no fall (N) "
                  "| RMSE (m/s) |",
                  "| --- | --- | --- | --- | --- | --- |"]
        for r in push_rows(records):
            d = f"({r['direction'][0]:g}, {r['direction'][1]:g})"
            lines.append(f"| {d} | {LABELS.get(r['controller'], r['controller'])} | {r['trials']} | "
                         f"{fmt(r['max_force'], 0)} | {fmt(r['max_force_no_fall'], 0)} | {fmt(r['rmse'])} |")
    elif experiment == "terrain":
        lines += ["| Method | Uneven: max. height range (m) | trials | Slope: max. slope (deg) | trials |",
                  "| --- | --- | --- | --- | --- |"]
        for r in terrain_rows(records):
            lines.append(f"| {LABELS.get(r['controller'], r['controller'])} | {fmt(r['uneven'])} | "
                         f"{r['trials_uneven']} | {fmt(r['slope'], 1)} | {r['trials_slope']} |")
    else:
        biased = experiment == "biased_payload"
        head = "| Method | Payload | Trials | SR | RMSE v_x (m/s) |" + (" RMSE v_y (m/s) | g_y mean |" if biased
                                                                    else " mean calf τ_ff (N m) |")
        lines += [head, "| --- " * (head.count("|") - 1) + "|"]
        for r in payload_rows(records):
            if r["success_rate"] is None:
                continue  # no trial of this mass ran (listed below as failed to run)
            cells = [LABELS.get(r["controller"], r["controller"]), f"{r['kg']:g} kg", str(r["trials"]),
                     f"{r['success_rate']:.1f}", fmt(r["rmse_vx"])]
            cells += [fmt(r["rmse_vy"]), fmt(r["gravity_y"], 3)] if biased else [fmt(r["calf_tau_ff"], 1)]
            lines.append("| " + " | ".join(cells) + " |")
    errors = [r for r in records if r.get("status") != "ok"]
    if errors:
        lines += ["", f"{len(errors)} trial(s) failed to run: "
                  + ", ".join(f"`{r['trial_id']}` ({r.get('error')})" for r in errors)]
    return "\n".join(lines) + "\n"


# ---------------------------------------------------------------- plots


def _series(out: Path, trial_id: str) -> analysis.TrialSeries | None:
    path = out / "series" / f"{trial_id}.npz"
    return analysis.TrialSeries.load(path) if path.exists() else None


def _find(records, **spec_values) -> dict | None:
    for r in records:
        if r.get("status") == "ok" and all(r["spec"].get(k) == v for k, v in spec_values.items()):
            return r
    return None


def _plt():
    import matplotlib  # noqa: PLC0415

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # noqa: PLC0415

    return plt


def _late_window(s: analysis.TrialSeries, rec: dict, length_s: float,
                 after_start_s: float = 8.0) -> tuple[float, float]:
    """``length_s`` of steady walking: ending ``after_start_s`` after locomotion
    started, or at the end of the run (or the fall) if that comes first."""
    end = float(s.truth_t[-1]) if s.truth_t.size else 0.0
    if rec.get("fall_time_s") is not None:
        end = min(end, rec["fall_time_s"])
    start = rec.get("locomotion_start_s") or 0.0
    t1 = min(end, start + after_start_s)
    return t1 - length_s, t1


def _save(fig, path: Path) -> bool:
    """Lay out, write the PNG, free the figure; True (the plot was written)."""
    plt = _plt()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def plot_decoupling(out: Path, tracking: list[dict], payload: list[dict], path: Path,
                    length_s: float = 1.2) -> bool:
    """The paper's decoupling figure: FR calf q, action and q_ref (Ours, Baseline) and
    FR calf feed-forward torque without and with 10 kg (Ours)."""
    plt = _plt()
    joint = 2  # FR calf
    rows = [(c, _find(tracking, controller=c, trial=0)) for c in ("ours", "baseline")]
    series = {c: _series(out, r["trial_id"]) for c, r in rows if r}
    rows = [(c, r) for c, r in rows if series.get(c) is not None]  # runs without bags: no figure
    heavy = _find(payload, controller="ours", level=10.0, trial=0)
    if not rows:
        return False
    fig, axes = plt.subplots(len(rows) + 1, 1, figsize=(9, 2.6 * (len(rows) + 1)))
    for ax, (c, rec) in zip(axes, rows):
        s = series[c]
        t0, t1 = _late_window(s, rec, length_s)
        m, ma, mm = (analysis.window(s.low_t, t0, t1), analysis.window(s.action_t, t0, t1),
                     analysis.window(s.mpc_t, t0, t1))
        ax.plot(s.low_t[m], s.q[m, joint], label="joint position q")
        if ma.any():
            ax.step(s.action_t[ma], s.action[ma, joint], where="post", label="action (target q)")
        ax.plot(s.mpc_t[mm], s.q_ref[mm, joint], "--", label="MPC reference q_ref")
        ax.set_title(f"{LABELS[c]}: FR calf, 0.5 m/s")
        ax.set_ylabel("rad")
        ax.legend(fontsize=7, loc="upper right")
    ax = axes[-1]
    for label, rec in (("Ours, no payload (0.5 m/s)", rows[0][1] if rows[0][0] == "ours" else None),
                       ("Ours, 10 kg payload (0.3 m/s)", heavy)):
        s = _series(out, rec["trial_id"]) if rec else None
        if s is None:
            continue
        t0, t1 = _late_window(s, rec, length_s)
        m = analysis.window(s.mpc_t, t0, t1)
        # Aligned on the window start: the two runs have different lengths.
        ax.plot(s.mpc_t[m] - t0, s.tau_ff[m, joint], label=label)
    ax.set_title("FR calf feed-forward torque τ_ff (MPC)")
    ax.set_ylabel("N m")
    ax.set_xlabel("time in the window (s)")
    ax.legend(fontsize=7)
    return _save(fig, path)


def plot_payload(records: list[dict], path: Path, title: str) -> bool:
    plt = _plt()
    rows = payload_rows(records)
    if not rows:
        return False
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.6))
    for c in _controllers(records):
        rs = [r for r in rows if r["controller"] == c]
        kg = [r["kg"] for r in rs]
        axes[0].plot(kg, [np.nan if r["success_rate"] is None else r["success_rate"] for r in rs], "o-",
                     label=LABELS.get(c, c))
        axes[1].plot(kg, [r["calf_tau_ff"][0] if r["calf_tau_ff"] else np.nan for r in rs], "o-",
                     label=LABELS.get(c, c))
        axes[2].errorbar(kg, [r["rmse_vx"][0] if r["rmse_vx"] else np.nan for r in rs],
                         yerr=[r["rmse_vx"][1] if r["rmse_vx"] else 0.0 for r in rs], fmt="o-",
                         capsize=3, label=LABELS.get(c, c))
    for ax, label in zip(axes, ("success rate", "mean |calf τ_ff| of the MPC (N m)", "RMSE v_x (m/s)")):
        ax.set_xlabel("payload (kg)")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    return _save(fig, path)


def plot_gait(out: Path, records: list[dict], kg: float, path: Path, length_s: float = 2.0) -> bool:
    """Gait diagram (measured foot contacts) of each controller under ``kg``."""
    plt = _plt()
    found = [(c, _find(records, controller=c, level=kg, trial=0)) for c in _controllers(records)]
    found = [(c, r, _series(out, r["trial_id"])) for c, r in found if r]
    found = [(c, r, s) for c, r, s in found if s is not None]
    if not found:
        return False
    fig, axes = plt.subplots(len(found), 1, figsize=(9, 1.6 * len(found) + 0.6), squeeze=False)
    for ax, (c, rec, s) in zip(axes[:, 0], found):
        m = analysis.window(s.low_t, *_late_window(s, rec, length_s))
        t, contact = s.low_t[m], s.foot_force[m] > analysis.CONTACT_FORCE_THRESHOLD_N
        for leg, name in enumerate(("FR", "FL", "RR", "RL")):
            ax.fill_between(t, leg + 0.1, leg + 0.9, where=contact[:, leg], step="post", color=f"C{leg}")
        ax.set_yticks([0.5, 1.5, 2.5, 3.5], ["FR", "FL", "RR", "RL"])
        ax.set_title(f"{LABELS.get(c, c)}: foot contacts with {kg:g} kg (nominal: trot, 0.4 s cycle, duty 0.5)",
                     fontsize=9)
    axes[-1, 0].set_xlabel("sim time (s)")
    return _save(fig, path)


def plot_projected_gravity(out: Path, records: list[dict], kg: float, path: Path) -> bool:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 5))
    any_ = False
    for c in _controllers(records):
        rec = _find(records, controller=c, level=kg, trial=0)
        s = _series(out, rec["trial_id"]) if rec else None
        if s is None or rec["locomotion_start_s"] is None:
            continue
        m = analysis.window(s.truth_t, rec["locomotion_start_s"] + 1.0, rec["fall_time_s"])
        g = analysis.projected_gravity(s.quaternion[m])
        ax.scatter(g[::5, 0], g[::5, 1], s=4, alpha=0.5, label=LABELS.get(c, c))
        any_ = True
    if not any_:
        plt.close(fig)
        return False
    ax.set_xlabel("projected gravity x (body)")
    ax.set_ylabel("projected gravity y (body)")
    ax.set_title(f"Projected gravity, {kg:g} kg payload 7 cm along base y")
    ax.axhline(0, color="k", lw=0.5)
    ax.axvline(0, color="k", lw=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.legend(fontsize=8, markerscale=3)
    return _save(fig, path)


def plot_terrain_velocity(out: Path, records: list[dict], path: Path,
                          uneven_m: float = 0.05, slope_deg: float = 5.0) -> bool:
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(12, 3.6), sharey=True)
    any_ = False
    for ax, (cond, level, title) in zip(axes, (("uneven", uneven_m, f"uneven ground, height range {uneven_m:g} m"),
                                              ("slope", slope_deg, f"slope {slope_deg:g} deg"))):
        for c in _controllers(records):
            rec = _find(records, controller=c, condition=cond, level=level, trial=0)
            s = _series(out, rec["trial_id"]) if rec else None
            if s is None:
                continue
            ax.plot(s.truth_t, s.v_body[:, 0], lw=0.8, label=LABELS.get(c, c))
            any_ = True
        ax.axhline(P.TRACKING_COMMAND[0], color="k", ls="--", lw=0.8, label="command")
        ax.set_title(title)
        ax.set_xlabel("sim time (s)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("base v_x, body frame (m/s)")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    if any_:
        fig.savefig(path, dpi=110)
    plt.close(fig)
    return any_


def plot_push(records: list[dict], path: Path) -> bool:
    plt = _plt()
    rows = push_rows(records)
    if not rows:
        return False
    controllers = _controllers(records)
    fig, ax = plt.subplots(figsize=(7, 3.6))
    width = 0.8 / max(1, len(controllers))
    for i, c in enumerate(controllers):
        for j, d in enumerate(P.PUSH_DIRECTIONS):
            r = next((r for r in rows if r["controller"] == c and r["direction"] == d), None)
            if r and r["max_force"]:
                ax.bar(j + i * width, r["max_force"][0], width, yerr=r["max_force"][1], capsize=3,
                       color=f"C{i}", label=LABELS.get(c, c) if j == 0 else None)
    ax.set_xticks([j + width * (len(controllers) - 1) / 2 for j in range(len(P.PUSH_DIRECTIONS))],
                  [f"({d[0]:g}, {d[1]:g})" for d in P.PUSH_DIRECTIONS])
    ax.set_xlabel("push direction (x, y)")
    ax.set_ylabel("max. force held 5 s (N)")
    ax.legend(fontsize=8)
    return _save(fig, path)


def write_experiment_report(out: Path, experiment: str) -> list[Path]:
    """CSV, table.md and plots of one experiment; returns the files written."""
    records = load_records(out, experiment)
    if not records:
        return []
    folder = out / experiment
    folder.mkdir(parents=True, exist_ok=True)
    written = [folder / "trials.csv", folder / "table.md"]
    write_csv(records, written[0])
    written[1].write_text(markdown_table(experiment, records))
    plots = []
    if experiment == "tracking":
        plots.append((folder / "decoupling_fr_calf.png",
                      lambda p: plot_decoupling(out, records, load_records(out, "payload"), p)))
    elif experiment == "push":
        plots.append((folder / "max_force.png", lambda p: plot_push(records, p)))
    elif experiment == "terrain":
        plots.append((folder / "terrain_velocity.png", lambda p: plot_terrain_velocity(out, records, p)))
    elif experiment == "payload":
        plots.append((folder / "payload_metrics.png",
                      lambda p: plot_payload(records, p, "Payload on the base, 0.3 m/s")))
        plots.append((folder / "gait_10kg.png", lambda p: plot_gait(out, records, 10.0, p)))
    elif experiment == "biased_payload":
        plots.append((folder / "payload_metrics.png",
                      lambda p: plot_payload(records, p, "Payload 7 cm along base y, 0.3 m/s")))
        plots.append((folder / "projected_gravity_2.5kg.png",
                      lambda p: plot_projected_gravity(out, records, 2.5, p)))
    for path, make in plots:
        if make(path):
            written.append(path)
    return written
