"""Offline reference dataset of the CCMPC over the command grid, and its loader.

For every command of the grid (paper: vx in [-0.5, 1], vy in [-0.5, 0.5], wz in
[-1, 1], step 0.1: 16 x 11 x 21 = 3696 commands) gait cycles (0.4 s = 20 MPC
steps of 0.02 s) are rolled out in closed loop on the nonlinear single-rigid-body
model (``rollout.SrbdRollout``): the robot starts at exactly the desired state
(base at (0, 0, desired height), zero roll/pitch/yaw, base velocity = the
command, yaw rate = wz, feet under the nominal foot points), the controller
runs at the MPC rate (one call per 0.02 s step), its first-step GRFs are held
over the step.  The first ``warmup_cycles`` cycles are dropped: the first cycle
from the desired state is a transient (at 0.5 m/s its mean velocity is
(0.512, 0.056) m/s), the ones after it repeat (within 1 % of the command).  The
stored cycle is re-expressed in the frame of its own start (base at (0, 0, z),
yaw 0), and step ``k`` is stored at gait time ``t_k = k dt`` (the gait is a pure
function of time with period ``cycle_time``, so the data line up with
``t mod cycle_time`` online).  ``cycle_mean_velocity`` records how well each
stored cycle tracks its command.

Schema (``SCHEMA_VERSION`` 2; also stored in the file as the JSON string
``schema``).  ``C`` commands, ``S`` steps per cycle; float32 unless noted;
world frame = the roll-out's start frame (x forward at t = 0, z up); body frame
= the base frame (x forward, y left, z up); leg order FR, FL, RR, RL; joints in
Unitree motor order::

    commands            (C, 3) float64  vx, vy (m/s, body frame), wz (rad/s)
    grid_vx/vy/wz       (16,)/(11,)/(21,) float64  the grid axes; command index
                        c = (i_vx * n_vy + i_vy) * n_wz + i_wz
    time                (S,) float64    t_k = k dt within the cycle, s
    dt, cycle_time      () float64      s
    tau_ff              (C, S, 12)  -J^T f at the roll-out's joint angles, N m
    grf                 (C, S, 12)  GRFs (ground on foot), world, leg-major
                                    (FR fx fy fz, FL ...), N
    q_ref, dq_ref       (C, S, 12)  reference joint positions rad / velocities rad/s
    contact             (C, S, 4) uint8  reference contact (1 stance)
    phase_time_left     (C, S, 4)   time left in each leg's stance/swing phase, s
    foot_pos_ref        (C, S, 4, 3) reference foot-sphere centres, world, m
    base_pos            (C, S, 3)   base origin, world, m (starts at (0, 0, h))
    base_rpy            (C, S, 3)   roll, pitch, yaw (Z-Y-X), rad
    base_lin_vel_world  (C, S, 3)   base-origin velocity, world, m/s
    base_lin_vel_body   (C, S, 3)   same in the body frame, m/s
    base_ang_vel_world  (C, S, 3)   angular velocity, world, rad/s
    base_ang_vel_body   (C, S, 3)   same in the body frame, rad/s
    status              (C, S) int8 ``controller.MpcStatus`` of each step
    cycle_mean_velocity (C, 3) float64  mean body vx, vy (m/s) and wz (rad/s) over
                        the stored cycle
    schema, meta        () str      JSON: this schema; generator settings
                                    (config, robot mass, chance-constrained ...)

``ReferenceDataset.lookup(command, phase_time)`` returns the entry of the
nearest grid command and of step ``floor((phase_time mod cycle_time) / dt)``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import math
import sys
import time
import zipfile
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from go2_common.config import flatten

from .config import CommandLimits
from .controller import CcmpcController, ControllerOutput
from .errors import DatasetError
from .rollout import SrbdRollout

SCHEMA_VERSION = 2
#: Gait cycles rolled out and dropped before the stored one (see the module docstring).
WARMUP_CYCLES = 1

#: Per-step arrays: name -> (trailing shape, dtype).
STEP_FIELDS: dict[str, tuple[tuple[int, ...], str]] = {
    "tau_ff": ((12,), "float32"),
    "grf": ((12,), "float32"),
    "q_ref": ((12,), "float32"),
    "dq_ref": ((12,), "float32"),
    "contact": ((4,), "uint8"),
    "phase_time_left": ((4,), "float32"),
    "foot_pos_ref": ((4, 3), "float32"),
    "base_pos": ((3,), "float32"),
    "base_rpy": ((3,), "float32"),
    "base_lin_vel_world": ((3,), "float32"),
    "base_lin_vel_body": ((3,), "float32"),
    "base_ang_vel_world": ((3,), "float32"),
    "base_ang_vel_body": ((3,), "float32"),
    "status": ((), "int8"),
}

SCHEMA: dict[str, Any] = {
    "version": SCHEMA_VERSION,
    "frames": "world = roll-out start frame (z up); body = base frame; leg order FR, FL, RR, RL; "
    "joints in Unitree motor order",
    "index": "command c = (i_vx * n_vy + i_vy) * n_wz + i_wz; step k at t_k = k * dt",
    "global": {
        "commands": "(C, 3) float64 vx, vy [m/s body], wz [rad/s]",
        "grid_vx": "(n_vx,) float64",
        "grid_vy": "(n_vy,) float64",
        "grid_wz": "(n_wz,) float64",
        "time": "(S,) float64 s",
        "dt": "() float64 s",
        "cycle_time": "() float64 s",
        "cycle_mean_velocity": "(C, 3) float64 mean body vx, vy [m/s], wz [rad/s] of the stored cycle",
    },
    "per_step": {name: f"(C, S{''.join(', ' + str(d) for d in shape)}) {dtype}" for name, (shape, dtype) in
                 STEP_FIELDS.items()},
    "units": {
        "tau_ff": "N m (-J^T f)",
        "grf": "N, world, leg-major (FR fx fy fz, FL ...)",
        "q_ref": "rad",
        "dq_ref": "rad/s",
        "contact": "1 stance, 0 swing",
        "phase_time_left": "s",
        "foot_pos_ref": "m, world, foot-sphere centres",
        "base_pos": "m, world",
        "base_rpy": "rad, Z-Y-X",
        "base_lin_vel_world": "m/s",
        "base_lin_vel_body": "m/s",
        "base_ang_vel_world": "rad/s",
        "base_ang_vel_body": "rad/s",
        "status": "ccmpc_node.controller.MpcStatus",
    },
}


def grid_axis(lo: float, hi: float, step: float) -> np.ndarray:
    """``lo, lo + step, ..., hi`` (rounded to 1e-9 so that 0.1 steps are exact decimals)."""
    n = int(round((hi - lo) / step)) + 1
    if n < 1 or abs(lo + (n - 1) * step - hi) > 1e-6:
        raise ValueError(f"range [{lo}, {hi}] is not a multiple of step {step}")
    return np.round(lo + step * np.arange(n), 9)


#: Step of the paper's command grid, m/s and rad/s.
GRID_STEP = 0.1


def command_grid(
    vx: tuple[float, float] | None = None,
    vy: tuple[float, float] | None = None,
    wz: tuple[float, float] | None = None,
    step: float = GRID_STEP,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Grid axes and the (C, 3) command list in index order (see the schema); the
    ranges default to ``CommandLimits()`` (the paper's grid)."""
    limits = CommandLimits()
    vx, vy, wz = vx or limits.vx, vy or limits.vy, wz or limits.wz
    gx, gy, gw = grid_axis(*vx, step), grid_axis(*vy, step), grid_axis(*wz, step)
    cmds = np.stack(np.meshgrid(gx, gy, gw, indexing="ij"), axis=-1).reshape(-1, 3)
    return gx, gy, gw, cmds


def _progress(total: int, enabled: bool) -> Callable[[int], None]:
    if not enabled:
        return lambda n: None
    try:
        from tqdm import tqdm

        bar = tqdm(total=total, unit="cmd", file=sys.stderr, mininterval=1.0)

        def update(n: int) -> None:
            bar.update(n)
            if bar.n >= total:
                bar.close()

        return update
    except ImportError:  # pragma: no cover - tqdm is a dependency here
        state = {"done": 0, "t0": time.time(), "last": 0.0}

        def update(n: int) -> None:
            state["done"] += n
            now = time.time()
            if now - state["last"] > 2.0 or state["done"] >= total:
                state["last"] = now
                print(f"[dataset] {state['done']}/{total} commands, {now - state['t0']:.0f} s", file=sys.stderr)

        return update


def rollout_cycle(controller: CcmpcController, command: np.ndarray, steps: int, substeps: int = 10,
                  warmup_cycles: int = WARMUP_CYCLES
                  ) -> list[tuple[ControllerOutput, np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """The cycle after ``warmup_cycles`` cycles from the desired state, in the frame of
    its start (position (0, 0, z), yaw 0): per step (output, base pos, R, lin vel, ang
    vel).  The output's world-frame fields (GRFs, foot positions, base reference) are
    re-expressed the same way."""
    controller.reset()
    ro = SrbdRollout(controller, np.asarray(command, dtype=float), substeps=substeps)
    dt = controller.dt
    for _ in range(warmup_cycles * steps):
        ro.advance(ro.control(), dt)
    origin = ro.state.position.copy()
    yaw0 = math.atan2(ro.state.R[1, 0], ro.state.R[0, 0])
    c, s_ = math.cos(yaw0), math.sin(yaw0)
    Rz_T = np.array([[c, s_, 0.0], [-s_, c, 0.0], [0.0, 0.0, 1.0]])  # world -> cycle frame
    shift = np.array([origin[0], origin[1], 0.0])
    rows = []
    for _ in range(steps):
        s = ro.state
        out = ro.control()
        local = dataclasses.replace(
            out,
            grf_world=out.grf_world @ Rz_T.T,
            foot_position_ref=(out.foot_position_ref - shift) @ Rz_T.T,
        )
        rows.append((local, Rz_T @ (s.position - shift), Rz_T @ s.R, Rz_T @ s.lin_vel, Rz_T @ s.ang_vel))
        ro.advance(out, dt)
    return rows


def generate_reference_dataset(
    controller: CcmpcController,
    commands: np.ndarray | None = None,
    grid: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    progress: bool = True,
    warmup_cycles: int = WARMUP_CYCLES,
    workers: int = 1,
) -> dict[str, np.ndarray]:
    """Roll out one gait cycle per command (see the module docstring).

    Args:
        controller: the CCMPC (its config decides nominal / chance-constrained).
        commands: (C, 3); default: the full paper grid (``command_grid()``).
        grid: the grid axes matching ``commands`` (stored for the lookup); must be
            given with ``commands``.
        progress: show a progress bar on stderr.
        warmup_cycles: cycles rolled out and dropped before the stored one.
        workers: processes (> 1: each builds ``CcmpcController.from_model(controller.cfg)``,
            i.e. the packaged robot model, whatever ``controller``'s robot is).

    Returns:
        The arrays of the schema (without ``schema``/``meta``).
    """
    if commands is None:
        gx, gy, gw, commands = command_grid()
    else:
        if grid is None:
            raise ValueError("pass the grid axes with the commands")
        gx, gy, gw = (np.asarray(a, dtype=float) for a in grid)
        commands = np.asarray(commands, dtype=float)
        if commands.shape != (gx.size * gy.size * gw.size, 3):
            raise ValueError("commands do not match the grid axes")
    cfg = controller.cfg
    dt = controller.dt
    cycle = cfg.gait.cycle_time
    steps = int(round(cycle / dt))
    if abs(steps * dt - cycle) > 1e-9:
        raise ValueError("the gait cycle must be a whole number of MPC steps")
    C = commands.shape[0]
    update = _progress(C, progress)
    if workers > 1 and C > 1:
        data = _parallel_cycles(controller.cfg, commands, steps, warmup_cycles, workers, update)
    else:
        data = _empty_cycles(C, steps)
        for c in range(C):
            _store_cycle(data, c, rollout_cycle(controller, commands[c], steps, warmup_cycles=warmup_cycles))
            update(1)
    data.update(
        commands=commands,
        grid_vx=gx,
        grid_vy=gy,
        grid_wz=gw,
        time=np.arange(steps) * dt,
        dt=np.float64(dt),
        cycle_time=np.float64(cycle),
    )
    return data


def _empty_cycles(n: int, steps: int) -> dict[str, np.ndarray]:
    data = {name: np.zeros((n, steps) + shape, dtype=dtype) for name, (shape, dtype) in STEP_FIELDS.items()}
    data["cycle_mean_velocity"] = np.zeros((n, 3))
    return data


def _store_cycle(data: dict[str, np.ndarray], c: int, rows) -> None:
    """Write one command's ``rollout_cycle`` rows into index ``c`` of the arrays."""
    for k, (out, pos, R, v, w) in enumerate(rows):
        data["tau_ff"][c, k] = out.tau_ff
        data["grf"][c, k] = out.grf_world.reshape(12)
        data["q_ref"][c, k] = out.q_ref
        data["dq_ref"][c, k] = out.dq_ref
        data["contact"][c, k] = out.contact
        data["phase_time_left"][c, k] = out.phase_time_left
        data["foot_pos_ref"][c, k] = out.foot_position_ref
        data["base_pos"][c, k] = pos
        data["base_rpy"][c, k] = [math.atan2(R[2, 1], R[2, 2]), math.asin(max(-1.0, min(1.0, -R[2, 0]))),
                                  math.atan2(R[1, 0], R[0, 0])]
        data["base_lin_vel_world"][c, k] = v
        data["base_lin_vel_body"][c, k] = R.T @ v
        data["base_ang_vel_world"][c, k] = w
        data["base_ang_vel_body"][c, k] = R.T @ w
        data["status"][c, k] = int(out.status)
    data["cycle_mean_velocity"][c] = [data["base_lin_vel_body"][c, :, 0].mean(),
                                      data["base_lin_vel_body"][c, :, 1].mean(),
                                      data["base_ang_vel_world"][c, :, 2].mean()]


_WORKER_CONTROLLER: CcmpcController | None = None


def _worker_init(cfg) -> None:
    global _WORKER_CONTROLLER  # noqa: PLW0603  (one controller per worker process)
    _WORKER_CONTROLLER = CcmpcController.from_model(cfg)


def _worker_chunk(args) -> tuple[int, dict[str, np.ndarray]]:
    start, commands, steps, warmup = args
    data = _empty_cycles(len(commands), steps)
    for c, command in enumerate(commands):
        _store_cycle(data, c, rollout_cycle(_WORKER_CONTROLLER, command, steps, warmup_cycles=warmup))
    return start, data


def _parallel_cycles(cfg, commands: np.ndarray, steps: int, warmup: int, workers: int,
                     update: Callable[[int], None], chunk: int = 24) -> dict[str, np.ndarray]:
    """The cycles of ``commands`` on ``workers`` processes, each with its own controller
    built by ``CcmpcController.from_model(cfg)`` (the packaged robot model)."""
    import concurrent.futures  # noqa: PLC0415
    import multiprocessing  # noqa: PLC0415

    data = _empty_cycles(len(commands), steps)
    jobs = [(i, commands[i:i + chunk], steps, warmup) for i in range(0, len(commands), chunk)]
    with concurrent.futures.ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"),
                                                initializer=_worker_init, initargs=(cfg,)) as pool:
        for start, part in pool.map(_worker_chunk, jobs):
            for name, array in part.items():
                data[name][start:start + len(array)] = array
            update(len(part["status"]))
    return data


def periodicity_report(data: dict[str, np.ndarray]) -> dict[str, float]:
    """How well the stored cycles track their commands: the largest and the median
    planar mean-velocity error relative to the command's planar speed (commands
    below 0.1 m/s are taken as 0.1 m/s), and the largest yaw-rate error, rad/s."""
    cmd = np.asarray(data["commands"], dtype=float)
    mean = np.asarray(data["cycle_mean_velocity"], dtype=float)
    speed = np.maximum(np.hypot(cmd[:, 0], cmd[:, 1]), 0.1)
    rel = np.hypot(*(mean[:, :2] - cmd[:, :2]).T) / speed
    return {"max_rel_velocity_error": float(rel.max()), "median_rel_velocity_error": float(np.median(rel)),
            "share_within_1pct": float(np.mean(rel <= 0.01)),
            "max_yaw_rate_error": float(np.abs(mean[:, 2] - cmd[:, 2]).max())}


def dataset_meta(controller: CcmpcController, **extra: Any) -> dict[str, Any]:
    """Generator settings stored with the data."""
    cfg_flat = {k: (list(v) if isinstance(v, tuple) else v) for k, v in flatten(controller.cfg).items()}
    return {
        "schema_version": SCHEMA_VERSION,
        "generator": "ccmpc_node.dataset.generate_reference_dataset",
        "chance_constrained": bool(controller.cfg.chance.chance_constrained),
        "robot_mass": controller.robot.mass,
        "robot_inertia": np.asarray(controller.robot.inertia_body).tolist(),
        "robot_com_offset": np.asarray(controller.robot.com_offset_base).tolist(),
        "config": cfg_flat,
        **extra,
    }


def save_dataset(path: str | Path, data: dict[str, np.ndarray], meta: dict[str, Any]) -> str:
    """Write a compressed .npz (with ``schema`` and ``meta``); returns its sha256.

    The zip entries carry a fixed timestamp, so identical data give an identical
    file (the sha256 is a content fingerprint).  Readable with ``np.load``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = dict(data)
    arrays["schema"] = np.array(json.dumps(SCHEMA, sort_keys=True))
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True, default=float))
    tmp = path.with_name(path.name + ".tmp")
    with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, allowZip64=True) as zf:
        for name in sorted(arrays):
            info = zipfile.ZipInfo(name + ".npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arrays[name]), allow_pickle=False)
            zf.writestr(info, buf.getvalue())
    tmp.replace(path)
    return sha256_file(path)


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


@dataclasses.dataclass
class ReferenceSample:
    """One dataset entry (see the schema for units and frames)."""

    command: np.ndarray
    command_index: int
    step_index: int
    phase_time: float
    tau_ff: np.ndarray
    grf: np.ndarray  # (4, 3)
    q_ref: np.ndarray
    dq_ref: np.ndarray
    contact: np.ndarray
    phase_time_left: np.ndarray
    foot_pos_ref: np.ndarray
    base_pos: np.ndarray
    base_rpy: np.ndarray
    base_lin_vel_world: np.ndarray
    base_lin_vel_body: np.ndarray
    base_ang_vel_world: np.ndarray
    base_ang_vel_body: np.ndarray
    status: int


class ReferenceDataset:
    """Loader of a reference dataset file (or of the arrays in memory).

    Raises:
        DatasetError: missing file, missing arrays, wrong shapes or unknown schema.
    """

    def __init__(self, arrays: dict[str, np.ndarray]):
        missing = [k for k in ("commands", "grid_vx", "grid_vy", "grid_wz", "time", "dt", "cycle_time",
                               *STEP_FIELDS) if k not in arrays]
        if missing:
            raise DatasetError(f"dataset lacks arrays: {', '.join(missing)}")
        if "schema" in arrays:
            try:
                version = json.loads(str(arrays["schema"]))["version"]
            except (ValueError, KeyError, TypeError) as exc:
                raise DatasetError(f"unreadable schema entry: {exc}") from exc
            if version != SCHEMA_VERSION:
                raise DatasetError(f"dataset schema version {version}, expected {SCHEMA_VERSION}")
        self.meta: dict[str, Any] = {}
        if "meta" in arrays:
            try:
                self.meta = json.loads(str(arrays["meta"]))
            except ValueError as exc:
                raise DatasetError(f"unreadable meta entry: {exc}") from exc
        self.grid_vx = np.asarray(arrays["grid_vx"], dtype=float)
        self.grid_vy = np.asarray(arrays["grid_vy"], dtype=float)
        self.grid_wz = np.asarray(arrays["grid_wz"], dtype=float)
        self.commands = np.asarray(arrays["commands"], dtype=float)
        self.time = np.asarray(arrays["time"], dtype=float)
        self.dt = float(arrays["dt"])
        self.cycle_time = float(arrays["cycle_time"])
        C = self.grid_vx.size * self.grid_vy.size * self.grid_wz.size
        S = self.time.size
        if self.commands.shape != (C, 3):
            raise DatasetError(f"commands has shape {self.commands.shape}, expected ({C}, 3)")
        self.arrays: dict[str, np.ndarray] = {}
        for name, (shape, _) in STEP_FIELDS.items():
            a = np.asarray(arrays[name])
            if a.shape != (C, S) + shape:
                raise DatasetError(f"{name} has shape {a.shape}, expected {(C, S) + shape}")
            self.arrays[name] = a
        self.num_commands = C
        self.steps_per_cycle = S

    @classmethod
    def load(cls, path: str | Path) -> "ReferenceDataset":
        path = Path(path)
        if not path.is_file():
            raise DatasetError(f"dataset file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as f:
                arrays = {k: f[k] for k in f.files}
        except (OSError, ValueError) as exc:
            raise DatasetError(f"cannot read dataset {path}: {exc}") from exc
        return cls(arrays)

    @staticmethod
    def _nearest(axis: np.ndarray, value: np.ndarray) -> np.ndarray:
        if axis.size == 1:
            return np.zeros(np.shape(value), dtype=np.int64)
        step = (axis[-1] - axis[0]) / (axis.size - 1)
        idx = np.rint((np.asarray(value, dtype=float) - axis[0]) / step)
        return np.clip(idx, 0, axis.size - 1).astype(np.int64)

    def command_index(self, command: Iterable[float] | np.ndarray) -> np.ndarray | int:
        """Index of the nearest grid command (clipped to the grid); (..., 3) -> (...)."""
        c = np.asarray(command, dtype=float)
        ix = self._nearest(self.grid_vx, c[..., 0])
        iy = self._nearest(self.grid_vy, c[..., 1])
        iw = self._nearest(self.grid_wz, c[..., 2])
        idx = (ix * self.grid_vy.size + iy) * self.grid_wz.size + iw
        return int(idx) if idx.ndim == 0 else idx

    def step_index(self, phase_time: float | np.ndarray) -> np.ndarray | int:
        """Step of ``phase_time mod cycle_time`` (floor, with a 1e-9 s snap)."""
        t = np.mod(np.asarray(phase_time, dtype=float), self.cycle_time)
        k = np.floor((t + 1e-9) / self.dt).astype(np.int64) % self.steps_per_cycle
        return int(k) if k.ndim == 0 else k

    def lookup(self, command: Iterable[float] | np.ndarray, phase_time: float) -> ReferenceSample:
        """Entry of the nearest grid command at ``phase_time`` (s, taken mod the cycle)."""
        c = self.command_index(command)
        k = self.step_index(phase_time)
        a = self.arrays
        return ReferenceSample(
            command=self.commands[c].copy(),
            command_index=c,
            step_index=k,
            phase_time=float(np.mod(phase_time, self.cycle_time)),
            tau_ff=a["tau_ff"][c, k].astype(float),
            grf=a["grf"][c, k].astype(float).reshape(4, 3),
            q_ref=a["q_ref"][c, k].astype(float),
            dq_ref=a["dq_ref"][c, k].astype(float),
            contact=a["contact"][c, k].astype(bool),
            phase_time_left=a["phase_time_left"][c, k].astype(float),
            foot_pos_ref=a["foot_pos_ref"][c, k].astype(float),
            base_pos=a["base_pos"][c, k].astype(float),
            base_rpy=a["base_rpy"][c, k].astype(float),
            base_lin_vel_world=a["base_lin_vel_world"][c, k].astype(float),
            base_lin_vel_body=a["base_lin_vel_body"][c, k].astype(float),
            base_ang_vel_world=a["base_ang_vel_world"][c, k].astype(float),
            base_ang_vel_body=a["base_ang_vel_body"][c, k].astype(float),
            status=int(a["status"][c, k]),
        )

    def lookup_batch(self, commands: np.ndarray, phase_times: np.ndarray) -> dict[str, np.ndarray]:
        """Vectorised lookup: (B, 3) commands, (B,) times -> dict of (B, ...) arrays."""
        c = np.asarray(self.command_index(commands))
        k = np.asarray(self.step_index(phase_times))
        out = {name: a[c, k] for name, a in self.arrays.items()}
        out["command_index"] = c
        out["step_index"] = k
        return out
