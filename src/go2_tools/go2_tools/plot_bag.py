"""PNG plots of a bag of the Go2 stack: ``plot_bag BAG_DIR [-o OUT_DIR] [--leg FR]``.

Plots (each one is skipped, with a printed note, when its topics are not in the bag):

* ``velocity.png``: base velocity (``/sim/ground_truth`` nav_msgs/Odometry twist: linear
  x, y in the body frame ``child_frame_id``, yaw rate) vs the command (``/cmd_vel``
  geometry_msgs/Twist, held between messages, or a constant ``--cmd-vel VX,VY,WZ``);
* ``grf.png``: MPC ground reaction forces per leg (``/ccmpc/output`` MpcOutput.grf):
  normal force fz and tangential magnitude |fxy|;
* ``tau_ff.png``: MPC feed-forward torques per leg and joint (MpcOutput.tau_ff);
* ``joints_<LEG>.png``: one leg's measured joint positions (``/lowstate``
  LowState.motor_state[i].q) vs the policy action (``/policy/action``
  PolicyAction.action[i]) vs the MPC reference (MpcOutput.q_ref[i]);
* ``contact.png``: gait diagram of the MPC contact schedule (MpcOutput.contact), with
  the measured contacts (LowState.foot_force above ``--contact-threshold`` N) below it.

Time axis: seconds since the first plotted message, from the header stamps (sim time
in this stack) -- ``--time bag`` uses the bag's receive timestamps instead.
Joint order is Unitree's (FR, FL, RR, RL; hip, thigh, calf), index ``3 * leg + joint``.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from go2_common import names
from go2_common.constants import LEG_NAMES

JOINT_LABELS = ("hip", "thigh", "calf")

#: Relative names are looked up in the bag's namespace (``names.recorded_topic``);
#: an absolute one (``--mpc-topic /other/ccmpc/output``) is taken as it is.
DEFAULT_TOPICS = {
    "ground_truth": names.GROUND_TRUTH,
    "cmd_vel": names.CMD_VEL,
    "mpc": names.MPC_OUTPUT,
    "lowstate": names.LOWSTATE,
    "action": names.POLICY_ACTION,
}


@dataclass
class Series:
    """Time stamps (s, absolute) and rows of values of one topic."""

    t: list[float] = field(default_factory=list)
    rows: list = field(default_factory=list)
    bag_t: list[float] = field(default_factory=list)   # bag receive time, s

    def arrays(self, t0: float) -> tuple[np.ndarray, np.ndarray]:
        return np.asarray(self.t) - t0, np.asarray(self.rows, dtype=float)

    def __bool__(self) -> bool:
        return bool(self.t)


def _stamp(message, bag_ns: int, mode: str) -> float:
    header = getattr(message, "header", None)
    if mode == "header" and header is not None:
        # Sim time starts at 0, so a zero stamp is a valid time here.
        return header.stamp.sec + header.stamp.nanosec * 1e-9
    return bag_ns * 1e-9


def _extract(bag, topics: dict[str, str], time_mode: str, notes: list[str]) -> dict[str, Series]:
    """One pass over the bag: the fields each plot needs, per topic role."""
    expected = {
        "ground_truth": "nav_msgs/msg/Odometry",
        "cmd_vel": "geometry_msgs/msg/Twist",
        "mpc": "go2_msgs/msg/MpcOutput",
        "lowstate": "go2_msgs/msg/LowState",
        "action": "go2_msgs/msg/PolicyAction",
    }
    by_topic = {}
    for role, topic in topics.items():
        topic = names.recorded_topic(bag.topics, topic)  # a relative name: in the bag's namespace
        summary = bag.topics.get(topic)
        if summary is None:
            continue
        if summary.type != expected[role]:
            notes.append(f"{topic} has type {summary.type}, expected {expected[role]}: ignored")
            continue
        by_topic[topic] = role
    data: dict[str, Series] = {role: Series() for role in topics}
    data["mpc_contact"] = Series()
    data["mpc_tau"] = Series()
    data["mpc_qref"] = Series()
    data["foot_force"] = Series()
    if not by_topic:
        return data
    for m in bag.messages(list(by_topic)):
        role, msg = by_topic[m.topic], m.message
        t = _stamp(msg, m.timestamp, time_mode)
        if role == "ground_truth":
            tw = msg.twist.twist
            data[role].t.append(t)
            data[role].bag_t.append(m.timestamp * 1e-9)
            data[role].rows.append((tw.linear.x, tw.linear.y, tw.angular.z))
        elif role == "cmd_vel":  # no header: bag time (mapped onto the plot time later)
            data[role].t.append(m.timestamp * 1e-9)
            data[role].rows.append((msg.linear.x, msg.linear.y, msg.angular.z))
        elif role == "mpc":
            data["mpc"].t.append(t)
            data["mpc"].rows.append(np.asarray(msg.grf, dtype=float))
            for key, value in (("mpc_contact", msg.contact), ("mpc_tau", msg.tau_ff),
                               ("mpc_qref", msg.q_ref)):
                data[key].t.append(t)
                data[key].rows.append(np.asarray(value, dtype=float))
        elif role == "lowstate":
            data[role].t.append(t)
            data[role].rows.append([ms.q for ms in msg.motor_state])
            data["foot_force"].t.append(t)
            data["foot_force"].rows.append(np.asarray(msg.foot_force, dtype=float))
        elif role == "action":
            data[role].t.append(t)
            data[role].rows.append(np.asarray(msg.action, dtype=float))
    return data


def _step_values(t_cmd: np.ndarray, v_cmd: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Command held from each message to the next (zero before the first)."""
    index = np.searchsorted(t_cmd, t, side="right") - 1
    return np.where(index[:, None] >= 0, v_cmd[np.clip(index, 0, None)], 0.0)


def plot_bag(bag_path: str | Path, out_dir: str | Path | None = None, *, leg: str = "FR",
             cmd_vel: tuple[float, float, float] | None = None, time_mode: str = "header",
             contact_threshold: float = 20.0, topics: dict[str, str] | None = None,
             log=print) -> list[Path]:
    """Write the plots of the module docstring; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .bag_reader import BagReader

    leg = leg.upper()
    if leg not in LEG_NAMES:
        raise ValueError(f"unknown leg '{leg}': use one of {', '.join(LEG_NAMES)}")
    topics = {**DEFAULT_TOPICS, **(topics or {})}
    bag_path = Path(bag_path)
    out = Path(out_dir) if out_dir else (bag_path if bag_path.is_dir() else bag_path.parent) / "plots"
    out.mkdir(parents=True, exist_ok=True)
    notes: list[str] = []
    with BagReader(bag_path) as bag:
        topics = {role: names.recorded_topic(bag.topics, name) for role, name in topics.items()}
        if not bag.complete:
            notes.append(f"bag not closed properly ({'; '.join(bag.problems)}): plotting what "
                         f"was recovered")
        data = _extract(bag, topics, time_mode, notes)
    for note in notes:
        log(f"note: {note}")
    starts = [s.t[0] for key, s in data.items() if s and key != "cmd_vel"]
    t0 = min(starts) if starts else 0.0
    written: list[Path] = []

    def save(fig, name: str) -> None:
        path = out / name
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)
        log(f"wrote {path}")

    def skip(name: str, why: str) -> None:
        log(f"skipped {name}: {why}")

    # -- base velocity vs command
    gt = data["ground_truth"]
    if gt:
        t, v = gt.arrays(t0)
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
        command = None
        if data["cmd_vel"]:
            t_cmd, v_cmd = data["cmd_vel"].arrays(0.0)
            if time_mode == "header":
                # /cmd_vel has no header: its receive time is put on the plot's time base
                # through the ground truth's (receive time, stamp) pairs.
                t_cmd = np.interp(t_cmd, np.asarray(gt.bag_t), np.asarray(gt.t))
            command = (topics["cmd_vel"], _step_values(t_cmd - t0, v_cmd, t))
        elif cmd_vel is not None:
            command = ("--cmd-vel", np.tile(np.asarray(cmd_vel, dtype=float), (len(t), 1)))
        for i, (ax, label) in enumerate(zip(axes, ("vx [m/s] (body)", "vy [m/s] (body)",
                                                  "wz [rad/s]"))):
            ax.plot(t, v[:, i], label="ground truth", lw=1.0)
            if command is not None:
                ax.plot(t, command[1][:, i], "--", label=f"command ({command[0]})", lw=1.2)
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        axes[0].set_title("Base velocity vs command")
        if command is None:
            log("note: no /cmd_vel in the bag and no --cmd-vel: velocity plot without command")
        save(fig, "velocity.png")
    else:
        skip("velocity.png", f"no {topics['ground_truth']} (nav_msgs/msg/Odometry) in the bag")

    # -- GRFs
    mpc = data["mpc"]
    if mpc:
        t, grf = mpc.arrays(t0)
        grf = grf.reshape(len(t), 4, 3)
        fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 8))
        for i, ax in enumerate(axes):
            ax.plot(t, grf[:, i, 2], label="fz", lw=1.0)
            ax.plot(t, np.hypot(grf[:, i, 0], grf[:, i, 1]), label="|fxy|", lw=1.0)
            ax.set_ylabel(f"{LEG_NAMES[i]} [N]")
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[0].set_title("MPC ground reaction forces (world frame)")
        axes[-1].set_xlabel("time [s]")
        save(fig, "grf.png")
        t, tau = data["mpc_tau"].arrays(t0)
        fig, axes = plt.subplots(4, 1, sharex=True, figsize=(9, 8))
        for i, ax in enumerate(axes):
            for j, joint in enumerate(JOINT_LABELS):
                ax.plot(t, tau[:, 3 * i + j], label=joint, lw=1.0)
            ax.set_ylabel(f"{LEG_NAMES[i]} [N m]")
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[0].set_title("MPC feed-forward torques tau_ff = -J^T f")
        axes[-1].set_xlabel("time [s]")
        save(fig, "tau_ff.png")
    else:
        why = f"no {topics['mpc']} (go2_msgs/msg/MpcOutput) in the bag"
        skip("grf.png", why)
        skip("tau_ff.png", why)

    # -- one leg's joints: q vs action vs q_ref
    leg_index = LEG_NAMES.index(leg)
    sources = [("q (LowState)", data["lowstate"]), ("action (policy)", data["action"]),
               ("q_ref (MPC)", data["mpc_qref"])]
    present = [(label, s) for label, s in sources if s]
    name = f"joints_{leg}.png"
    if present:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(9, 7))
        for label, series in present:
            t, values = series.arrays(t0)
            for j, ax in enumerate(axes):
                style = "-" if label.startswith("q (") else "--" if "action" in label else ":"
                # the 50 Hz action is held between messages: draw it as steps
                draw = "steps-post" if "action" in label else "default"
                ax.plot(t, values[:, 3 * leg_index + j], style, label=label, lw=1.1,
                        drawstyle=draw)
        for j, ax in enumerate(axes):
            ax.set_ylabel(f"{JOINT_LABELS[j]} [rad]")
            ax.grid(alpha=0.3)
        axes[0].legend(loc="upper right", fontsize=8)
        axes[0].set_title(f"{leg} leg joint positions")
        axes[-1].set_xlabel("time [s]")
        missing = [label for label, s in sources if not s]
        if missing:
            log(f"note: {name} without {', '.join(missing)} (topic not in the bag)")
        save(fig, name)
    else:
        skip(name, f"none of {topics['lowstate']}, {topics['action']}, {topics['mpc']} "
                   f"in the bag")

    # -- contact schedule (gait diagram)
    contact = data["mpc_contact"]
    measured = data["foot_force"]
    if contact or measured:
        fig, ax = plt.subplots(figsize=(9, 3.8))
        rows = []
        if contact:
            rows.append(("plan", contact, 0.5, "tab:blue"))
        if measured:
            rows.append(("meas.", measured, contact_threshold, "tab:orange"))
        ticks, labels = [], []
        for leg_i in range(4):
            for k, (kind, series, threshold, color) in enumerate(rows):
                t, values = series.arrays(t0)
                y = (3 - leg_i) * (len(rows) + 0.6) + (len(rows) - 1 - k)
                on = values[:, leg_i] >= threshold
                dt = np.diff(t, append=t[-1] + (np.median(np.diff(t)) if len(t) > 1 else 0.002))
                spans = _spans(t, dt, on)
                ax.broken_barh(spans, (y + 0.1, 0.8), facecolors=color)
                ticks.append(y + 0.5)
                labels.append(f"{LEG_NAMES[leg_i]} {kind}" if len(rows) > 1 else LEG_NAMES[leg_i])
        ax.set_yticks(ticks)
        ax.set_yticklabels(labels)
        ax.set_xlabel("time [s]")
        title = "Contact schedule (bars: stance)"
        if measured:
            title += f"; meas.: foot_force > {contact_threshold:g} N"
        ax.set_title(title)
        ax.grid(axis="x", alpha=0.3)
        if not contact:
            log(f"note: contact.png without the MPC schedule ({topics['mpc']} not in the bag)")
        save(fig, "contact.png")
    else:
        skip("contact.png", f"no {topics['mpc']} and no {topics['lowstate']} in the bag")
    return written


def _spans(t: np.ndarray, dt: np.ndarray, on: np.ndarray) -> list[tuple[float, float]]:
    spans, start = [], None
    for i, flag in enumerate(on):
        if flag and start is None:
            start = t[i]
        if start is not None and (not flag or i == len(on) - 1):
            end = t[i] if not flag else t[i] + dt[i]
            spans.append((start, end - start))
            start = None
    return spans


def _parse_cmd(text: str) -> tuple[float, float, float]:
    parts = [float(p) for p in text.replace(" ", "").split(",")]
    if len(parts) != 3:
        raise argparse.ArgumentTypeError("--cmd-vel takes VX,VY,WZ (three numbers)")
    return parts[0], parts[1], parts[2]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="plot_bag", description=__doc__.split("\n\n")[0],
                                     epilog="Each plot is skipped with a note when its topics "
                                            "are absent.")
    parser.add_argument("bag", help="bag directory (or .mcap/.db3 file)")
    parser.add_argument("-o", "--out-dir", help="output folder (default: BAG/plots)")
    parser.add_argument("--leg", default="FR", choices=LEG_NAMES, type=str.upper,
                        help="leg of the joint plot (default FR)")
    parser.add_argument("--cmd-vel", type=_parse_cmd, metavar="VX,VY,WZ",
                        help="constant velocity command to draw when the bag has no /cmd_vel")
    parser.add_argument("--time", dest="time_mode", choices=("header", "bag"), default="header",
                        help="time axis: header stamps (default; sim time) or bag receive time")
    parser.add_argument("--contact-threshold", type=float, default=20.0, metavar="N",
                        help="foot force above which a foot counts as in contact (default 20)")
    for role, topic in DEFAULT_TOPICS.items():
        parser.add_argument(f"--{role.replace('_', '-')}-topic", dest=f"topic_{role}",
                            default=topic, help=f"(default {topic})")
    args = parser.parse_args(argv)
    topics = {role: getattr(args, f"topic_{role}") for role in DEFAULT_TOPICS}
    try:
        written = plot_bag(args.bag, args.out_dir, leg=args.leg, cmd_vel=args.cmd_vel,
                           time_mode=args.time_mode, contact_threshold=args.contact_threshold,
                           topics=topics)
    except Exception as exc:  # noqa: BLE001 - a readable error for a bad bag path
        from .bag_reader import BagError

        if isinstance(exc, (BagError, ValueError)):
            print(f"plot_bag: error: {exc}", file=sys.stderr)
            return 2
        raise
    if not written:
        print("plot_bag: nothing to plot (none of the expected topics is in the bag)",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
