"""Ablation sweeps: ``run_experiments.py --sweep ccmpc.KEY=V1,V2 [...]``.

A sweep is the grid (Cartesian product) of its axes; every grid point is one CCMPC
parameter file over the defaults (and over ``--ccmpc-params`` when given) and one
full run of the chosen protocols in its own folder ``<out>/<point>/`` (trials,
tables, plots, resumable as any run).  ``SWEEP.md`` puts the points side by side,
one table per experiment, and ``sweep_<experiment>.png`` plots the headline metric
against a one-axis sweep's values.

Only CCMPC parameters are swept: the bringup hands a parameter file to the CCMPC
alone (``bringup.py --ccmpc-params``).  Keys are the CCMPC's parameter names
(``ros2 param list /go2/ccmpc``), prefixed with ``ccmpc.``.
"""

from __future__ import annotations

import dataclasses
import itertools
import re
from pathlib import Path
from typing import Any

import yaml

from go2_common.config import load_ros_parameters, unflatten
from go2_common.controllers import LABELS
from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import report as R

#: The node whose parameters a sweep sets, as its keys start.
SWEPT_NODE = "ccmpc"
#: File name of a point's parameter file inside its folder.
POINT_PARAMS = "ccmpc_params.yaml"


class SweepError(ValueError):
    """A ``--sweep`` that cannot run; the message names the axis and why."""


@dataclasses.dataclass(frozen=True)
class SweepAxis:
    key: str  #: the CCMPC parameter, e.g. ``mpc.friction_coefficient``
    values: tuple[Any, ...]  #: YAML scalars (numbers, booleans, strings) or lists


@dataclasses.dataclass(frozen=True)
class SweepPoint:
    settings: tuple[tuple[str, Any], ...]  #: (key, value) per axis, in axis order

    @property
    def name(self) -> str:
        """Path-safe folder name, e.g. ``mpc.friction_coefficient=0.4``."""
        parts = [f"{k}={_text(v)}" for k, v in self.settings]
        return re.sub(r"[^A-Za-z0-9_.=,+-]+", "_", "__".join(parts))

    @property
    def label(self) -> str:
        return ", ".join(f"{k} = {_text(v)}" for k, v in self.settings)


def _text(value: Any) -> str:
    return ",".join(map(_text, value)) if isinstance(value, (list, tuple)) else str(value).lower() \
        if isinstance(value, bool) else f"{value:g}" if isinstance(value, float) else str(value)


def parse_axis(text: str) -> SweepAxis:
    """``ccmpc.mpc.friction_coefficient=0.4,0.6`` -> SweepAxis; values are YAML
    (``true``, ``1e-6``, ``[0.1, 0.2]``: commas inside brackets belong to the list)."""
    key, sep, values = text.partition("=")
    key = key.strip()
    if not sep or not values.strip():
        raise SweepError(f"--sweep {text!r}: expected KEY=V1,V2,... (e.g. "
                         "ccmpc.mpc.friction_coefficient=0.4,0.6)")
    node, dot, param = key.partition(".")
    if node != SWEPT_NODE or not dot or not param:
        raise SweepError(f"--sweep {text!r}: only CCMPC parameters can be swept (keys "
                         f"'{SWEPT_NODE}.<parameter>', e.g. ccmpc.mpc.friction_coefficient): the "
                         "bringup hands a parameter file to the CCMPC alone")
    items = [v.strip() for v in re.split(r",(?![^\[]*\])", values) if v.strip()]
    try:
        parsed = tuple(_value(v) for v in items)
    except yaml.YAMLError as exc:
        raise SweepError(f"--sweep {text!r}: a value is no YAML: {exc}") from exc
    if len(set(map(repr, parsed))) != len(parsed):
        raise SweepError(f"--sweep {text!r}: a value is given twice")
    return SweepAxis(param, parsed)


def _value(text: str) -> Any:
    """A YAML value, with YAML 1.1's strings that read as numbers (``1e-6``) as numbers."""
    value = yaml.safe_load(text)
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            pass
    return value


def grid(axes: list[SweepAxis]) -> list[SweepPoint]:
    keys = [a.key for a in axes]
    if len(set(keys)) != len(keys):
        raise SweepError(f"--sweep: a parameter is swept twice ({', '.join(keys)})")
    return [SweepPoint(tuple(zip(keys, values))) for values in itertools.product(*(a.values for a in axes))]


def point_parameters(point: SweepPoint, base: Path | None = None) -> dict[str, Any]:
    """The point's CCMPC ``ros__parameters`` (nested): ``base``'s, then the point's values."""
    flat = _flatten(load_ros_parameters(base, SWEPT_NODE)) if base is not None else {}
    flat.update(dict(point.settings))
    return unflatten(flat)


def _flatten(params: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """``{"a": {"b": 1}, "c.d": 2}`` -> ``{"a.b": 1, "c.d": 2}``: nested or dotted ROS parameter
    names (a parameter file may use either) as dotted ones."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[prefix + key] = value
    return out


def write_point_params(point: SweepPoint, folder: Path, base: Path | None = None) -> Path:
    """Write the point's parameter file to ``folder/ccmpc_params.yaml`` and check it the
    way the bringup will (``cli.ccmpc_params_problem``); raises SweepError naming the point."""
    from go2_bringup.cli import ccmpc_params_problem  # noqa: PLC0415 (imports the CCMPC config)

    folder.mkdir(parents=True, exist_ok=True)
    path = folder / POINT_PARAMS
    body = {f"/**/{SWEPT_NODE}": {"ros__parameters": point_parameters(point, base)}}
    text = f"# Sweep point {point.label}" + (f", over {base}" if base else "") + "\n"
    path.write_text(text + yaml.safe_dump(body, sort_keys=True))
    problem = ccmpc_params_problem(path)
    if problem:
        raise SweepError(f"sweep point {point.label}: {problem}")
    return path


# ---------------------------------------------------------------- report


def _headline(experiment: str, records: list[dict]) -> tuple[list[str], dict[str, list[str]]]:
    """(column names, controller -> cells) of one point's headline metrics."""
    if experiment == "tracking":
        cols = ["Trials", "Falls", "RMSE v_x (m/s)", "RMSE ω_z (rad/s)", "Progress (m)", "|Heading drift| (deg)"]
        rows = {}
        for r in R.tracking_rows(records):
            ok = [x for x in R._ok(records) if x["spec"]["controller"] == r["controller"]]
            rows[r["controller"]] = [str(r["trials"]), str(r["falls"]), R.fmt(r["rmse_vx"], 3),
                                     R.fmt(r["rmse_wz"], 3), R.fmt(R.mean_std(x.get("progress_m") for x in ok)),
                                     R.fmt(R.mean_std(abs(x["heading_drift_deg"]) for x in ok
                                                      if x.get("heading_drift_deg") is not None), 1)]
        return cols, rows
    if experiment == "push":
        dirs = [d for d in P.PUSH_DIRECTIONS if any(r["spec"]["condition"] == P.direction_label(d) for r in records)]
        cols = [f"Push ({d[0]:g}, {d[1]:g}), walking (N)" for d in dirs]
        rows: dict[str, list[str]] = {}
        by = {(r["controller"], r["direction"]): r for r in R.push_rows(records)}
        for c in R._controllers(records):
            rows[c] = [R.fmt(by[(c, d)]["max_force"], 0) if (c, d) in by else "/" for d in dirs]
        return cols, rows
    if experiment == "terrain":
        return (["Uneven: max. height (m)", "Slope: max. (deg)"],
                {r["controller"]: [R.fmt(r["uneven"]), R.fmt(r["slope"], 1)] for r in R.terrain_rows(records)})
    rows_ = R.payload_rows(records)
    kgs = sorted({r["kg"] for r in rows_})
    cols = [f"SR at {kg:g} kg" for kg in kgs]
    by = {(r["controller"], r["kg"]): r for r in rows_}
    rows = {}
    for c in R._controllers(records):
        rows[c] = [f"{by[(c, kg)]['success_rate']:.1f}" if (c, kg) in by and by[(c, kg)]["success_rate"]
                   is not None else "/" for kg in kgs]
    return cols, rows


def sweep_markdown(out: Path, axes: list[SweepAxis], points: list[SweepPoint],
                   experiments: tuple[str, ...]) -> str:
    lines = ["# Sweep", "", "Generated by `scripts/run_experiments.py --sweep`; each point ran in "
             "`<point>/` (its parameter file `ccmpc_params.yaml`, trials, tables). Mean ± std over trials.",
             "", "Axes: " + "; ".join(f"`ccmpc.{a.key}` = {', '.join(map(_text, a.values))}" for a in axes), ""]
    for experiment in experiments:
        per_point = [(p, R.load_records(out / p.name, experiment)) for p in points]
        if not any(recs for _, recs in per_point):
            continue
        cols = next(_headline(experiment, recs)[0] for _, recs in per_point if recs)
        lines += [f"## {experiment}", "", "| Point | Method | " + " | ".join(cols) + " |",
                  "| --- " * (len(cols) + 2) + "|"]
        for point, recs in per_point:
            if not recs:
                lines.append(f"| {point.label} | (not run) |" + " |" * len(cols))
                continue
            point_cols, rows = _headline(experiment, recs)
            for c, cells in rows.items():
                cells = cells if point_cols == cols else ["(other levels)"] * len(cols)
                lines.append(f"| {point.label} | {LABELS.get(c, c)} | " + " | ".join(cells) + " |")
        errors = sum(r.get("status") != "ok" for _, recs in per_point for r in recs)
        if errors:
            lines += ["", f"{errors} trial(s) failed to run (see each point's table.md)."]
        lines.append("")
    return "\n".join(lines)


#: The number each experiment's sweep plot shows per point and controller.
PLOT_METRIC = {"tracking": ("rmse_vx", "RMSE v_x (m/s)"), "push": ("max_force_n", "max. force held, walking (N)"),
               "terrain": ("walked", "share of levels walked"), "payload": ("no_fall", "share of trials without a fall"),
               "biased_payload": ("no_fall", "share of trials without a fall")}


def plot_sweep(out: Path, axis: SweepAxis, points: list[SweepPoint], experiment: str, path: Path) -> bool:
    """Headline metric (mean ± std over the point's trials) against a numeric axis."""
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in axis.values):
        return False
    key, ylabel = PLOT_METRIC[experiment]
    data: dict[str, list[tuple[float, float, float]]] = {}
    for point in points:
        x = float(dict(point.settings)[axis.key])
        recs = R._ok(R.load_records(out / point.name, experiment))
        # One line per controller, and per direction for pushes.
        groups = sorted({(r["spec"]["controller"], r["spec"]["condition"] if experiment == "push" else "")
                         for r in recs})
        for c, condition in groups:
            ms = R.mean_std(float(r[key]) for r in recs if r["spec"]["controller"] == c
                            and (not condition or r["spec"]["condition"] == condition) and r.get(key) is not None)
            if ms:
                label = LABELS.get(c, c) + (f" {condition}" if condition else "")
                data.setdefault(label, []).append((x, *ms))
    if not data:
        return False
    plt = R._plt()
    fig, ax = plt.subplots(figsize=(6, 4))
    for c, pts in data.items():
        pts.sort()
        ax.errorbar([p[0] for p in pts], [p[1] for p in pts], yerr=[p[2] for p in pts], marker="o",
                    capsize=3, label=c)
    ax.set_xticks(sorted(float(v) for v in axis.values))  # the swept values, not matplotlib's
    ax.set_xlabel(f"ccmpc.{axis.key}")
    ax.set_ylabel(ylabel)
    ax.set_title(f"{experiment}: sweep of {axis.key}")
    ax.legend(fontsize=8)
    return R._save(fig, path)


def write_sweep_report(out: Path, axes: list[SweepAxis], points: list[SweepPoint],
                       experiments: tuple[str, ...]) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    path = out / "SWEEP.md"
    path.write_text(sweep_markdown(out, axes, points, experiments))
    written = [path]
    if len(axes) == 1:
        for experiment in experiments:
            png = out / f"sweep_{experiment}.png"
            if plot_sweep(out, axes[0], points, experiment, png):
                written.append(png)
    return written
