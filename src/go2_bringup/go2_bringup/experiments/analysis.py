"""Trial metrics from a trial's bag and bringup summary (ROS-free; numpy + rosbags).

``load_trial_series`` reads the few topics the experiments need from a rosbag2
into arrays (``TrialSeries``); ``trial_metrics`` turns the series plus the
bringup summary into the flat record stored per trial.  Everything past the
bag reading works on arrays and is unit-tested with hand-computed numbers.

Frames and units: ground-truth positions in the world (odom) frame, m; base
velocities in the body frame, m/s; projected gravity is the unit gravity
direction in the body frame (``(0, 0, -1)`` when level); torques N m; time is
sim time (header stamps), s.  Joint order is Unitree's (FR, FL, RR, RL; hip,
thigh, calf): the calf joints are indices 2, 5, 8, 11.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from go2_bringup.experiments import protocols as P
from go2_common import names

CALF_JOINTS = (2, 5, 8, 11)
#: A foot whose measured contact force is above this is in contact (gait diagrams), N.
CONTACT_FORCE_THRESHOLD_N = 20.0

#: The topics read, by their relative names (found in the bag's namespace, ``recorded_topic``).
TOPICS = {"truth": names.GROUND_TRUTH, "mpc": names.MPC_OUTPUT, "lowstate": names.LOWSTATE,
          "action": names.POLICY_ACTION}


@dataclasses.dataclass
class TrialSeries:
    """Time series of one trial (see the module docstring for frames and units)."""

    truth_t: np.ndarray  #: (n,)
    position: np.ndarray  #: (n, 3) world
    quaternion: np.ndarray  #: (n, 4) w, x, y, z
    v_body: np.ndarray  #: (n, 3)
    w_body: np.ndarray  #: (n, 3)
    mpc_t: np.ndarray  #: (m,)
    tau_ff: np.ndarray  #: (m, 12)
    q_ref: np.ndarray  #: (m, 12)
    mpc_contact: np.ndarray  #: (m, 4)
    low_t: np.ndarray  #: (k,)
    q: np.ndarray  #: (k, 12)
    foot_force: np.ndarray  #: (k, 4)
    action_t: np.ndarray  #: (j,)
    action: np.ndarray  #: (j, 12)

    def save(self, path: Path) -> None:
        """Compressed .npz; values as float32 (plots), times as float64 (exact stamps)."""
        arrays = {k: (v if k.endswith("_t") else v.astype(np.float32))
                  for k, v in dataclasses.asdict(self).items()}
        np.savez_compressed(path, **arrays)

    @classmethod
    def load(cls, path: Path) -> "TrialSeries":
        with np.load(path) as data:
            return cls(**{f.name: data[f.name].astype(float) for f in dataclasses.fields(cls)})


def _stamp(msg) -> float:
    return msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9


def load_trial_series(bag_path: str | Path, lowstate_every: int = 5) -> TrialSeries:
    """The experiment topics of a bag as arrays; the LowStates are kept every
    ``lowstate_every``-th message (100 Hz of 500 Hz is plenty for plots)."""
    from go2_tools.bag_reader import BagReader  # noqa: PLC0415  (rosbags import is slow)

    rows = {key: [] for key in ("truth", "mpc", "lowstate", "action")}
    low_seen = 0
    with BagReader(bag_path) as bag:
        by_topic = {names.recorded_topic(bag.topics, name): key for key, name in TOPICS.items()}
        topics = [t for t in by_topic if t in bag.topics]
        for m in bag.messages(topics):
            key, msg = by_topic[m.topic], m.message
            if key == "truth":
                p, o = msg.pose.pose.position, msg.pose.pose.orientation
                v, w = msg.twist.twist.linear, msg.twist.twist.angular
                rows[key].append((_stamp(msg), p.x, p.y, p.z, o.w, o.x, o.y, o.z,
                                  v.x, v.y, v.z, w.x, w.y, w.z))
            elif key == "mpc":
                rows[key].append(np.concatenate(([_stamp(msg)], msg.tau_ff, msg.q_ref, msg.contact)))
            elif key == "lowstate":
                low_seen += 1
                if (low_seen - 1) % lowstate_every == 0:
                    rows[key].append(np.concatenate(([_stamp(msg)], [ms.q for ms in msg.motor_state],
                                                     msg.foot_force)))
            else:
                rows[key].append(np.concatenate(([_stamp(msg)], msg.action)))

    def table(key: str, width: int) -> np.ndarray:
        return np.asarray(rows[key], dtype=float).reshape(-1, width)

    truth, mpc, low, act = table("truth", 14), table("mpc", 29), table("lowstate", 17), table("action", 13)
    return TrialSeries(truth_t=truth[:, 0], position=truth[:, 1:4], quaternion=truth[:, 4:8],
                       v_body=truth[:, 8:11], w_body=truth[:, 11:14],
                       mpc_t=mpc[:, 0], tau_ff=mpc[:, 1:13], q_ref=mpc[:, 13:25],
                       mpc_contact=mpc[:, 25:29], low_t=low[:, 0], q=low[:, 1:13],
                       foot_force=low[:, 13:17], action_t=act[:, 0], action=act[:, 1:13])


def projected_gravity(quaternions_wxyz: np.ndarray) -> np.ndarray:
    """Unit gravity direction in the body frame, (n, 3), for (n, 4) w-x-y-z quaternions:
    ``R^T (0, 0, -1)``, i.e. minus the third row of R."""
    q = np.asarray(quaternions_wxyz, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    w, x, y, z = q.T
    # Third row of the rotation matrix (body -> world) of each quaternion.
    r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
    return -np.stack([r20, r21, r22], axis=1)


def window(t: np.ndarray, start: float, end: float | None) -> np.ndarray:
    """Boolean mask of ``start <= t < end`` (no upper bound when end is None)."""
    t = np.asarray(t)
    mask = t >= start
    return mask & (t < end) if end is not None else mask


def series_metrics(series: TrialSeries, start_s: float, end_s: float | None) -> dict:
    """Metrics of the locomotion window ``[start_s, end_s)`` (end: the fall or the run end).

    * ``distance_x_m``: world x advanced by the base over the window;
    * ``calf_tau_ff_nm``: mean |feed-forward torque| of each calf joint (4 values) and
      ``calf_tau_ff_mean_nm`` their mean;
    * ``gravity_xy_mean`` / ``gravity_xy_std``: mean and std of the x and y components
      of the projected gravity (body frame; 0 when level);
    * ``tilt_deg_mean``: mean angle between body z and the vertical.
    """
    out: dict = {}
    m = window(series.truth_t, start_s, end_s)
    if m.any():
        pos = series.position[m]
        out["distance_x_m"] = float(pos[-1, 0] - pos[0, 0])
        g = projected_gravity(series.quaternion[m])
        out["gravity_xy_mean"] = [float(v) for v in g[:, :2].mean(axis=0)]
        out["gravity_xy_std"] = [float(v) for v in g[:, :2].std(axis=0)]
        out["tilt_deg_mean"] = float(np.degrees(np.arccos(np.clip(-g[:, 2], -1.0, 1.0))).mean())
    mm = window(series.mpc_t, start_s, end_s)
    if mm.any():
        calf = np.abs(series.tau_ff[mm][:, CALF_JOINTS]).mean(axis=0)
        out["calf_tau_ff_nm"] = [float(v) for v in calf]
        out["calf_tau_ff_mean_nm"] = float(calf.mean())
    return out


def yaw_of(quaternions_wxyz: np.ndarray) -> np.ndarray:
    """(n,) yaw (Z-Y-X) of (n, 4) w-x-y-z quaternions, rad."""
    q = np.asarray(quaternions_wxyz, dtype=float).reshape(-1, 4)
    w, x, y, z = q.T
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def path_criterion(series: TrialSeries, locomotion_start_s: float, command):
    """``(start_s, end_s) -> bool``: ``protocols.level_walked`` on the trial's ground truth,
    with the heading at the start of locomotion as the reference."""
    yaw = yaw_of(series.quaternion)
    xy = series.position[:, :2]
    i0 = int(np.searchsorted(series.truth_t, locomotion_start_s))
    heading0 = float(yaw[min(i0, yaw.size - 1)])
    return lambda start, end: P.level_walked(series.truth_t, xy, yaw, start, end, command, heading0)


def trial_metrics(spec: P.TrialSpec, summary: dict, series: TrialSeries | None) -> dict:
    """The flat record of one finished trial: the summary's figures plus the
    protocol's own (``planar_rmse``, push ``max_force_n``, window metrics)."""
    rec = {key: summary.get(key) for key in ("fell", "fall_time_s", "locomotion_start_s", "rmse_vx",
                                             "rmse_vy", "rmse_wz", "estimator_vel_rmse", "rtf",
                                             "wall_s", "duration_s", "mpc_fallbacks", "progress_m",
                                             "heading_drift_deg", "lateral_drift_m")}
    if rec["rmse_vx"] is not None and rec["rmse_vy"] is not None:
        rec["planar_rmse"] = math.hypot(rec["rmse_vx"], rec["rmse_vy"])
    start = rec["locomotion_start_s"]
    if spec.experiment == "push":
        rec["push_frame"] = P.push_frame(spec)
        rec["max_force_no_fall_n"] = None if start is None else P.max_force_held(spec, rec["fall_time_s"])
        rec["max_force_n"] = None
        if start is not None and series is not None and series.truth_t.size:
            rec["max_force_n"] = P.max_force_held(spec, rec["fall_time_s"], walked=path_criterion(
                series, start, spec.cmd_vel))
    elif spec.experiment in ("terrain", "payload", "biased_payload"):
        rec["walked"] = P.walked_the_level(spec, {**summary, **rec})
        rec["no_fall"] = not rec["fell"] if rec["fell"] is not None else None
    if series is not None and start is not None:
        # Skip the first second of locomotion (the gait starting), as the summary's RMSE does.
        rec.update(series_metrics(series, start + 1.0, rec["fall_time_s"]))
    return rec
