"""The paper's reported numbers and ``results/REPORT.md``, which puts ours beside them.

The paper's tables are transcribed from ``shared/paper/decoupled_locomotion_paper.tex``
(sim-to-real, horizontal disturbances, complex terrains, biased payloads).  The
report is regenerated from the result files on every ``run_experiments.py``
run; the hand-written discussion lives in ``<out>/DISCUSSION.md`` and is
included verbatim, so regenerating never loses it.
"""

from __future__ import annotations

import datetime
from pathlib import Path

from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import report as R

#: Table "Sim-to-real velocity tracking": RMSE (m/s), mean and std.
SIM2REAL = {"baseline": {"Isaac Gym": (0.03, 0.02), "PyBullet": (0.14, 0.03), "Real": (0.21, 0.08)},
            "baseline_dr": {"Isaac Gym": (0.03, 0.01), "PyBullet": (0.12, 0.03), "Real": (0.20, 0.07)},
            "ours": {"Isaac Gym": (0.04, 0.01), "PyBullet": (0.07, 0.05), "Real": (0.13, 0.08)}}
#: Table "Horizontal disturbances": direction -> controller -> (max force N, RMSE mean, std).
PUSH = {(1.0, 0.0): {"baseline": (60, 0.39, 0.22), "baseline_dr": (60, 0.45, 0.25), "ours": (105, 0.26, 0.10)},
        (-1.0, 0.0): {"baseline": (50, 0.47, 0.13), "baseline_dr": (40, 0.46, 0.13), "ours": (75, 0.20, 0.08)},
        (0.0, 1.0): {"baseline": (20, 0.24, 0.06), "baseline_dr": (25, 0.26, 0.06), "ours": (40, 0.15, 0.05)}}
#: Table "Complex terrains": (max uneven height range m, max slope deg).
TERRAIN = {"baseline": (0.05, 5), "baseline_dr": (0.06, 7), "ours": (0.07, 13)}
#: Table "Biased payloads": controller -> kg -> (SR, RMSE vx (mean, std) | None, RMSE vy | None).
BIASED = {"baseline": {2.5: (0, None, None), 5.0: (0, None, None), 7.5: (0, None, None)},
          "baseline_dr": {2.5: (1, (0.11, 0.06), (0.16, 0.07)), 5.0: (0, None, None), 7.5: (0, None, None)},
          "ours": {2.5: (1, (0.03, 0.02), (0.02, 0.01)), 5.0: (1, (0.04, 0.03), (0.02, 0.01)),
                   7.5: (1, (0.05, 0.03), (0.03, 0.03))}}


def _pm(v) -> str:
    return "/" if v is None else f"{v[0]:.2f} ± {v[1]:.2f}"


def _paper_tables() -> dict[str, str]:
    L = R.LABELS
    sim2real = ["| Method | Isaac Gym | PyBullet | Real |", "| --- | --- | --- | --- |"]
    sim2real += [f"| {L[c]} | " + " | ".join(_pm(v[k]) for k in ("Isaac Gym", "PyBullet", "Real")) + " |"
                 for c, v in SIM2REAL.items()]
    push = ["| Direction (x, y) | Method | Max. force (N) | RMSE (m/s) |", "| --- | --- | --- | --- |"]
    for d, rows in PUSH.items():
        push += [f"| ({d[0]:g}, {d[1]:g}) | {L[c]} | {f} | {m:.2f} ± {s:.2f} |" for c, (f, m, s) in rows.items()]
    terrain = ["| Method | Max. height range (m) | Max. slope (deg) |", "| --- | --- | --- |"]
    terrain += [f"| {L[c]} | {h:.2f} | {d} |" for c, (h, d) in TERRAIN.items()]
    biased = ["| Method | Payload | SR | RMSE v_x (m/s) | RMSE v_y (m/s) |", "| --- | --- | --- | --- | --- |"]
    for c, rows in BIASED.items():
        biased += [f"| {L[c]} | {kg:g} kg | {sr} | {_pm(vx)} | {_pm(vy)} |" for kg, (sr, vx, vy) in rows.items()]
    return {"tracking": "\n".join(sim2real), "push": "\n".join(push), "terrain": "\n".join(terrain),
            "payload": ("The paper shows the payload results as a figure (success rate, mean calf "
                        "feed-forward torque and RMSE per payload), without a table."),
            "biased_payload": "\n".join(biased)}


TITLES = {"tracking": "Velocity tracking at 0.5 m/s on flat ground (the sim-to-real table's columns)",
          "push": "Horizontal disturbances",
          "terrain": "Complex terrains",
          "payload": "Heavy payloads (0.3 m/s)",
          "biased_payload": "Biased payloads (7 cm along base y, 0.3 m/s)"}


#: Where ``run_experiments.py --engine pybullet`` writes by default, relative to the main
#: results folder: its tracking trials are the sim-to-real table's PyBullet column.
PYBULLET_SUBDIR = "pybullet"


def sim_to_real_table(out: Path) -> str | None:
    """Our sim-to-real table: RMSE v_x in the training environment
    (``<out>/sim2real/training_env.json``, from ``scripts/evaluate_policies.py``), in the
    full ROS stack on MuJoCo (the tracking trials) and on PyBullet (the tracking trials of
    ``<out>/pybullet``), beside the paper's three columns."""
    import json  # noqa: PLC0415

    env_path = out / "sim2real" / "training_env.json"
    training = json.loads(env_path.read_text())["results"] if env_path.exists() else {}
    stack = {r["controller"]: r for r in R.tracking_rows(R.load_records(out, "tracking"))}
    pybullet = {r["controller"]: r for r in R.tracking_rows(R.load_records(out / PYBULLET_SUBDIR, "tracking"))}
    if not training and not stack:
        return None
    lines = ["| Method | Training env (MuJoCo, ours) | Full ROS stack (MuJoCo, ours) | "
             "Full ROS stack (PyBullet, ours) | Isaac Gym (paper) | PyBullet (paper) | Real (paper) |",
             "| --- " * 7 + "|"]
    for c in ("baseline", "baseline_dr", "ours"):
        t = training.get(c)
        cells = [R.LABELS[c],
                 f"{t['rmse_vx_mean']:.3f} ± {t['rmse_vx_std']:.3f}" if t else "/",
                 R.fmt(stack[c]["rmse_vx"], 3) if c in stack else "/",
                 R.fmt(pybullet[c]["rmse_vx"], 3) if c in pybullet else "/"]
        cells += [_pm(SIM2REAL[c][k]) for k in ("Isaac Gym", "PyBullet", "Real")]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def evaluation_rules() -> list[str]:
    """REPORT.md's section on how trials are judged and what is drawn per trial (from the
    protocol constants, so that it cannot disagree with them)."""
    lo, hi = P.FRICTION_RANGE
    slo, shi = P.MOTOR_STRENGTH_RANGE
    return [
        "## How trials are judged", "",
        f"- **Walking criterion** (the tables lead with it): a level counts as held only if, for its "
        f"whole interval, the robot did not fall, its mean velocity along the commanded direction "
        f"(taken in the heading at the start of locomotion) was at least "
        f"{P.WALKING_MIN_SPEED_FRACTION:.0%} of the command, and its heading stayed within "
        f"±{P.WALKING_MAX_HEADING_DEG:g}° of the start. For terrain and payload levels: progress "
        f"along the start heading of at least {P.WALKING_MIN_SPEED_FRACTION:.0%} of the commanded "
        f"distance, and the final heading within ±{P.WALKING_MAX_HEADING_DEG:g}°.",
        "- **The paper's criterion** (no fall for the whole level) is reported beside it "
        "(`max_force_no_fall_n`, the push table's second force column).",
        f"- **Pushes** are continuous horizontal forces on the base CoM in the robot's heading "
        f"frame (`push_frame` = `{P.PUSH_FRAME}`), from {P.PUSH_START_N:g} N, "
        f"+{P.PUSH_STEP_N:g} N every {P.PUSH_INTERVAL_S:g} s.",
        f"- **Draws per trial**, from the trial's seed, on top of the sensor noise (which also "
        f"draws the IMU biases): ground friction U({lo:g}, {hi:g}); motor strength "
        f"U({slo:g}, {shi:g}); start yaw U(-180°, 180°), not on terrain; push onset delay "
        f"U(0, {P.GAIT_CYCLE_S:g} s); payload placement ±{100 * P.PAYLOAD_JITTER_M:g} cm in x "
        "and y.",
        "- **Every trial records** world-frame `progress_m`, `heading_drift_deg` and "
        "`lateral_drift_m` (trials.csv).", ""]


def write_report(out: Path) -> Path:
    """(Re)write ``<out>/REPORT.md`` from the tables in ``<out>/<experiment>/``."""
    paper = _paper_tables()
    lines = ["# Experiments: results beside the paper's", "",
             f"Generated by `scripts/run_experiments.py` on {datetime.date.today().isoformat()} from the "
             "trial records under `trials/`; every trial ran the full ROS stack (bridge in lockstep, "
             "estimator + LLC, CCMPC at 500 Hz, policy at 50 Hz) in MuJoCo and recorded a rosbag2 "
             "(`bags/`, not committed: ~10 MB per trial).  Protocols: "
             "`src/go2_bringup/go2_bringup/experiments/protocols.py`.  Tables: mean ± std over trials.", ""]
    lines += evaluation_rules()
    discussion = out / "DISCUSSION.md"
    if discussion.exists():
        lines += [discussion.read_text().strip(), ""]
    for exp in P.EXPERIMENTS:
        folder = out / exp
        lines += [f"## {TITLES[exp]}", ""]
        table = folder / "table.md"
        if table.exists():
            lines += ["**This implementation** (MuJoCo, full ROS stack):", "", table.read_text().strip(), ""]
        else:
            lines += ["*Not run yet.*", ""]
        second = out / PYBULLET_SUBDIR / exp / "table.md"
        if second.exists():
            lines += ["**PyBullet** (the second engine behind the same bridge: `run_experiments.py "
                      "--engine pybullet`, docs/pybullet.md):", "", second.read_text().strip(), ""]
        lines += ["**Paper:**", "", paper[exp], ""]
        if exp == "tracking":
            table = sim_to_real_table(out)
            if table:
                lines += ["**Sim-to-real table** (velocity RMSE v_x, m/s; the paper's sim-to-sim "
                          "step is Isaac Gym -> PyBullet, ours is the training environment -> the "
                          "full ROS stack with online CCMPC and the Kalman estimator):", "", table, ""]
        for png in sorted(folder.glob("*.png")):
            lines += [f"![{png.stem}]({exp}/{png.name})", ""]
    path = out / "REPORT.md"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines).rstrip() + "\n")
    return path
