"""The paper's experiment protocols as trial specifications (ROS-free).

Each protocol turns ``(controllers, trials, seed)`` into *chains*: a chain is a
list of *stages* run in order, a stage a list of trials that may run in
parallel.  A chain stops at the first stage that fails (escalating protocols:
terrain difficulty, payload mass); the trials of stages never reached are not
run and the report says the level was not reached.  Chains are independent, so
``--jobs`` runs trials of different chains side by side.

Protocols (the paper's "Simulation Experiments" and "Hardware Experiments",
here all in simulation, through the full ROS stack in lockstep):

* ``tracking``        0.5 m/s on flat ground for 20 s; velocity RMSE.
* ``push``            continuous horizontal force on the base CoM along (1, 0),
                      (-1, 0) and (0, 1) of the robot's heading frame (``frame=body``:
                      it turns with the robot, "from the front, side, and back"),
                      10 N from the start of locomotion plus ``PUSH_STEP_N`` every
                      ``PUSH_INTERVAL_S``, until the robot falls (or
                      ``PUSH_MAX_N``); one run per trial, command 0.5 m/s.  A level
                      is held under the *walking* criterion (``level_walked``) when
                      for its whole interval the robot did not fall, kept at least
                      ``WALKING_MIN_SPEED_FRACTION`` of the commanded speed along the
                      commanded direction and kept its heading within
                      ``WALKING_MAX_HEADING_DEG`` of the start; the paper's own
                      criterion (no fall) is reported beside it.
* ``terrain``         uneven ground of increasing height range and slopes of
                      increasing angle, 10 s of locomotion at 0.5 m/s per level;
                      a chain per (controller, terrain kind, trial).
* ``payload``         payload on the base from 2.5 kg in 2.5 kg steps at 0.3 m/s,
                      10 s of locomotion per level; a chain per controller whose
                      stages are the masses, each stage ``trials`` runs.
* ``biased_payload``  the same with the payload 7 cm along the base y axis.

Times: the estimator node's safety machine stands the robot up before it walks
(passive 0.2 s + stand-up 1.8 s + hold 0.5 s, ``SafetyConfig`` of the estimator node), so
locomotion starts at ``LOCOMOTION_START_S`` of sim time; disturbances start then
and every "10 s" of the paper is 10 s of locomotion after it.
"""

from __future__ import annotations

import dataclasses
import json
import math
import re

import numpy as np

from sim_bridge_node.engines import ENGINES

#: Sim time at which the controller enters LOCOMOTION (stand-up finished), s.
LOCOMOTION_START_S = 2.5
#: Locomotion time each terrain / payload level must survive, s (the paper's 10 s).
LEVEL_DURATION_S = 10.0
TRACKING_DURATION_S = 20.0
TRACKING_COMMAND = (0.5, 0.0, 0.0)
PAYLOAD_COMMAND = (0.3, 0.0, 0.0)

PUSH_DIRECTIONS = ((1.0, 0.0), (-1.0, 0.0), (0.0, 1.0))
PUSH_START_N = 10.0
PUSH_STEP_N = 5.0
PUSH_INTERVAL_S = 5.0
#: The highest force tried; a run that holds it ends there (the paper's best is 105 N).
PUSH_MAX_N = 130.0

#: Frame of the protocol's pushes (``--scenario push:...,frame=``).
PUSH_FRAME = "body"
#: Walking criterion of a level: mean velocity along the commanded direction at least
#: this fraction of the command ...
WALKING_MIN_SPEED_FRACTION = 0.5
#: ... and the heading within this of the heading at the start of locomotion, deg.
WALKING_MAX_HEADING_DEG = 30.0

UNEVEN_HEIGHTS_M = (0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09, 0.10, 0.12)
SLOPES_DEG = (3.0, 5.0, 7.0, 9.0, 11.0, 13.0, 15.0, 17.0, 19.0)

PAYLOADS_KG = (2.5, 5.0, 7.5, 10.0, 12.5, 15.0, 17.5, 20.0)
BIASED_PAYLOAD_OFFSET_Y_M = 0.07

EXPERIMENTS = ("tracking", "push", "terrain", "payload", "biased_payload")

#: Per-trial randomisation on top of the sensor noise (whose IMU biases are drawn from
#: the same seed), drawn from the trial's seed (``trial_draws``): ground friction, motor
#: strength, the start heading (not on terrain, whose slope has a direction), the push
#: onset within a gait cycle, and the payload's placement.
FRICTION_RANGE = (0.6, 1.0)
MOTOR_STRENGTH_RANGE = (0.9, 1.1)
#: Gait cycle (s) over which the push onset is drawn (the CCMPC's trot).
GAIT_CYCLE_S = 0.4
PAYLOAD_JITTER_M = 0.01


@dataclasses.dataclass(frozen=True)
class TrialDraws:
    """The random conditions of one trial (see ``trial_draws``)."""

    friction: float | None  #: ground friction coefficient; None: the scene's
    push_delay_s: float  #: added to every push start, s, in [0, GAIT_CYCLE_S)
    payload_offset_xy_m: tuple[float, float]  #: added to the payload's base-frame x, y, m
    motor_strength: float | None = None  #: factor on the motors' torque; None: nominal
    initial_yaw_deg: float | None = None  #: start heading, deg; None: 0


#: No randomisation (``ProtocolSettings(randomize=False)``).
NO_DRAWS = TrialDraws(None, 0.0, (0.0, 0.0))


def trial_draws(seed: int) -> TrialDraws:
    """Draws of a trial from its seed alone (so a rerun draws the same)."""
    rng = np.random.default_rng((seed, 17))
    friction = float(np.round(rng.uniform(*FRICTION_RANGE), 3))
    delay = float(np.round(rng.uniform(0.0, GAIT_CYCLE_S), 3))
    jitter = np.round(rng.uniform(-PAYLOAD_JITTER_M, PAYLOAD_JITTER_M, 2), 4)
    strength = float(np.round(rng.uniform(*MOTOR_STRENGTH_RANGE), 3))
    yaw = float(np.round(rng.uniform(-180.0, 180.0), 1))
    return TrialDraws(friction, delay, (float(jitter[0]), float(jitter[1])), strength, yaw)


@dataclasses.dataclass(frozen=True)
class TrialSpec:
    """One run of ``bringup.py``: what it runs and how it is filed."""

    experiment: str
    controller: str
    condition: str  #: e.g. ``flat``, ``push(1,0)``, ``uneven``, ``slope``, ``payload``
    level: float | None  #: the difficulty value: height (m), slope (deg), mass (kg); None if none
    trial: int  #: index among the repeats of this condition and level
    seed: int  #: sensor noise and uneven-terrain seed of the bridge
    cmd_vel: tuple[float, float, float]
    duration_s: float  #: sim time, s
    scenario: tuple[str, ...]  #: ``--scenario`` items
    #: The bridge's sensor noise (``bringup.py --sensor-noise``), seeded by ``seed``.
    #: On: a lockstep run is deterministic, so without noise every repeat of a
    #: condition would be the same run; with it the repeats differ as runs on a
    #: robot would, and mean +- std over them means something.
    sensor_noise: bool = True
    #: CCMPC parameter file over its defaults (``bringup.py --ccmpc-params``); "" = none.
    ccmpc_params: str = ""
    #: The bridge's physics engine (``bringup.py --engine``).
    engine: str = ENGINES[0]

    def to_dict(self) -> dict:
        """The spec as a trial record stores it (JSON: tuples as lists); ``from_dict`` inverts it."""
        return json.loads(json.dumps(dataclasses.asdict(self)))

    @classmethod
    def from_dict(cls, data: dict) -> "TrialSpec":
        """The spec of a trial record's ``spec`` (``dataclasses.asdict`` of one, as JSON)."""
        s = dict(data)
        s["cmd_vel"], s["scenario"] = tuple(s["cmd_vel"]), tuple(s["scenario"])
        return cls(**s)

    @property
    def trial_id(self) -> str:
        """A path-safe unique name: ``<experiment>/<controller>/<condition>[_<level>]/trial<NN>``."""
        cond = self.condition if self.level is None else f"{self.condition}_{self.level:g}"
        cond = re.sub(r"[^A-Za-z0-9_.-]+", "_", cond).strip("_")
        return f"{self.experiment}/{self.controller}/{cond}/trial{self.trial:02d}"

    def bringup_args(self) -> list[str]:
        args = ["--controller", self.controller, "--duration", f"{self.duration_s:g}",
                "--seed", str(self.seed), "--cmd-vel", *(f"{v:g}" for v in self.cmd_vel)]
        if self.sensor_noise:
            args.append("--sensor-noise")
        if self.ccmpc_params:
            args += ["--ccmpc-params", self.ccmpc_params]
        if self.engine != ENGINES[0]:
            args += ["--engine", self.engine]
        for item in self.scenario:
            args += ["--scenario", item]
        return args


Stage = list[TrialSpec]
Chain = list[Stage]


def _trial_seed(seed: int, trial: int) -> int:
    return seed * 1000 + trial


@dataclasses.dataclass(frozen=True)
class ProtocolSettings:
    """Durations and levels of the protocols; the defaults are the paper's.
    ``reduced()`` is the short version CI runs to check the pipeline end to end."""

    tracking_duration_s: float = TRACKING_DURATION_S
    level_duration_s: float = LEVEL_DURATION_S
    push_max_n: float = PUSH_MAX_N
    uneven_heights_m: tuple[float, ...] = UNEVEN_HEIGHTS_M
    slopes_deg: tuple[float, ...] = SLOPES_DEG
    payloads_kg: tuple[float, ...] = PAYLOADS_KG
    push_directions: tuple[tuple[float, float], ...] = PUSH_DIRECTIONS
    #: Per-trial draws (``trial_draws``) on top of the sensor noise.
    randomize: bool = True
    #: CCMPC parameter file of every trial (an ablation); "" = the defaults.
    ccmpc_params: str = ""
    #: The bridge's physics engine of every trial (``sim_bridge_node.engines.ENGINES``).
    engine: str = ENGINES[0]

    @classmethod
    def reduced(cls) -> "ProtocolSettings":
        return cls(tracking_duration_s=5.0, level_duration_s=3.0, push_max_n=PUSH_START_N,
                   uneven_heights_m=UNEVEN_HEIGHTS_M[:1], slopes_deg=SLOPES_DEG[:1],
                   payloads_kg=PAYLOADS_KG[:1], push_directions=PUSH_DIRECTIONS[:1])


PAPER = ProtocolSettings()


def push_schedule(max_n: float = PUSH_MAX_N) -> list[tuple[float, float]]:
    """``[(start_s, force_n), ...]``: the force levels of the push protocol in sim time."""
    levels, force, start = [], PUSH_START_N, LOCOMOTION_START_S
    while force <= max_n + 1e-9:
        levels.append((start, force))
        force += PUSH_STEP_N
        start += PUSH_INTERVAL_S
    return levels


def push_scenario(direction: tuple[float, float], max_n: float = PUSH_MAX_N,
                  delay_s: float = 0.0) -> tuple[str, ...]:
    """Continuous pushes, each replacing the previous one (the bridge holds one push),
    every start ``delay_s`` later than the schedule (the onset's gait phase)."""
    dx, dy = direction
    return tuple(f"push:fx={dx * f:g},fy={dy * f:g},t={t + delay_s:g},frame={PUSH_FRAME}"
                 for t, f in push_schedule(max_n))


def _friction_item(draws: TrialDraws, heading: bool = True) -> tuple[str, ...]:
    """The draws' scenario items: friction, motor strength and (``heading``) start yaw."""
    items = [] if draws.friction is None else [f"friction:mu={draws.friction:g}"]
    if draws.motor_strength is not None:
        items.append(f"motors:strength={draws.motor_strength:g}")
    if heading and draws.initial_yaw_deg is not None:
        items.append(f"start:yaw={draws.initial_yaw_deg:g}")
    return tuple(items)


def _draws(cfg: "ProtocolSettings", seed: int) -> TrialDraws:
    return trial_draws(seed) if cfg.randomize else NO_DRAWS


def push_levels(spec: TrialSpec) -> list[tuple[float, float, float]]:
    """``[(start_s, end_s, force_n), ...]`` of a push trial, read back from its scenario:
    level k lasts from its start to the start of level k + 1 (the last to the run's end)."""
    from go2_common.scenario import parse_scenario  # noqa: PLC0415

    pushes = sorted(parse_scenario(list(spec.scenario)).pushes, key=lambda p: p.start_s)
    ends = [p.start_s for p in pushes[1:]] + [spec.duration_s]
    return [(p.start_s, end, math.hypot(*p.force[:2])) for p, end in zip(pushes, ends)]


def push_frame(spec: TrialSpec) -> str | None:
    """The frame of a push trial's forces (``body`` / ``world``), None without pushes."""
    from go2_common.scenario import parse_scenario  # noqa: PLC0415

    frames = {p.frame for p in parse_scenario(list(spec.scenario)).pushes}
    return "+".join(sorted(frames)) if frames else None


def level_walked(t: np.ndarray, xy: np.ndarray, yaw: np.ndarray, start_s: float, end_s: float,
                 command: tuple[float, float, float], heading0: float) -> bool:
    """The walking criterion over ``[start_s, end_s]`` (see the module docstring).

    ``t`` (n,) s, ``xy`` (n, 2) world m, ``yaw`` (n,) rad: the ground-truth path;
    ``command``: (vx, vy, wz) in the body frame; ``heading0``: yaw at the start of
    locomotion, rad, which also sets the world direction of the command.  False
    when the window holds fewer than two samples.
    """
    mask = (t >= start_s) & (t <= end_s)
    if np.count_nonzero(mask) < 2:
        return False
    speed = math.hypot(command[0], command[1])
    drift = np.abs((np.unwrap(yaw[mask]) - heading0 + math.pi) % (2 * math.pi) - math.pi)
    if np.degrees(drift.max()) > WALKING_MAX_HEADING_DEG:
        return False
    if speed < 1e-9:
        return True
    c, s = math.cos(heading0), math.sin(heading0)
    direction = np.array([c * command[0] - s * command[1], s * command[0] + c * command[1]]) / speed
    tw, pw = t[mask], xy[mask]
    velocity_along = float((pw[-1] - pw[0]) @ direction) / max(tw[-1] - tw[0], 1e-9)
    return velocity_along >= WALKING_MIN_SPEED_FRACTION * speed


def max_force_held(spec: TrialSpec, fall_time_s: float | None, walked=None) -> float:
    """Largest push force of ``spec`` held for its whole interval, N (0: none).

    Without ``walked`` the paper's criterion: the interval ended before the fall, or
    the robot did not fall.  With ``walked`` (a function ``(start_s, end_s) -> bool``,
    e.g. ``level_walked`` on the trial's path) the level must also pass it.
    """
    limit = math.inf if fall_time_s is None else fall_time_s
    held = [force for start, end, force in push_levels(spec)
            if end <= limit + 1e-6 and (walked is None or walked(start, end))]
    return max(held, default=0.0)


def direction_label(direction: tuple[float, float]) -> str:
    return f"push({direction[0]:g},{direction[1]:g})"


def tracking(controllers, trials: int, seed: int, cfg: ProtocolSettings = PAPER) -> list[Chain]:
    return [[[TrialSpec("tracking", c, "flat", None, k, s, TRACKING_COMMAND, cfg.tracking_duration_s,
                        ("flat", *_friction_item(_draws(cfg, s))))]]
            for c in controllers for k in range(trials) for s in [_trial_seed(seed, k)]]


def push(controllers, trials: int, seed: int, cfg: ProtocolSettings = PAPER) -> list[Chain]:
    chains = []
    for d in cfg.push_directions:
        for c in controllers:
            for k in range(trials):
                s = _trial_seed(seed, k)
                draws = _draws(cfg, s)
                duration = push_schedule(cfg.push_max_n)[-1][0] + PUSH_INTERVAL_S + draws.push_delay_s
                scenario = (*_friction_item(draws), *push_scenario(d, cfg.push_max_n, draws.push_delay_s))
                chains.append([[TrialSpec("push", c, direction_label(d), None, k, s, TRACKING_COMMAND,
                                          duration, scenario)]])
    return chains


def terrain(controllers, trials: int, seed: int, cfg: ProtocolSettings = PAPER) -> list[Chain]:
    duration = LOCOMOTION_START_S + cfg.level_duration_s
    chains = []
    for c in controllers:
        for k in range(trials):
            s = _trial_seed(seed, k)
            mu = _friction_item(_draws(cfg, s), heading=False)
            chains.append([[TrialSpec("terrain", c, "uneven", h, k, s, TRACKING_COMMAND, duration,
                                      (f"uneven:h={h:g},seed={s}", *mu))] for h in cfg.uneven_heights_m])
            chains.append([[TrialSpec("terrain", c, "slope", d, k, s, TRACKING_COMMAND, duration,
                                      (f"slope:deg={d:g}", *mu))] for d in cfg.slopes_deg])
    return chains


def _payload(experiment: str, offset_y: float, controllers, trials: int, seed: int,
             cfg: ProtocolSettings) -> list[Chain]:
    duration = LOCOMOTION_START_S + cfg.level_duration_s

    def spec(c: str, kg: float, k: int) -> TrialSpec:
        s = _trial_seed(seed, k)
        draws = _draws(cfg, s)
        x, y = draws.payload_offset_xy_m[0], offset_y + draws.payload_offset_xy_m[1]
        return TrialSpec(experiment, c, "payload", kg, k, s, PAYLOAD_COMMAND, duration,
                         (f"payload:kg={kg:g},x={x:g},y={y:g},t={LOCOMOTION_START_S:g}",
                          *_friction_item(draws)))

    return [[[spec(c, kg, k) for k in range(trials)] for kg in cfg.payloads_kg] for c in controllers]


def payload(controllers, trials: int, seed: int, cfg: ProtocolSettings = PAPER) -> list[Chain]:
    return _payload("payload", 0.0, controllers, trials, seed, cfg)


def biased_payload(controllers, trials: int, seed: int, cfg: ProtocolSettings = PAPER) -> list[Chain]:
    return _payload("biased_payload", BIASED_PAYLOAD_OFFSET_Y_M, controllers, trials, seed, cfg)


PROTOCOLS = {"tracking": tracking, "push": push, "terrain": terrain, "payload": payload,
             "biased_payload": biased_payload}


def chains_for(experiment: str, controllers, trials: int, seed: int,
               settings: ProtocolSettings = PAPER) -> list[Chain]:
    if experiment not in PROTOCOLS:
        raise ValueError(f"unknown experiment {experiment!r}; choose from {', '.join(EXPERIMENTS)}")
    if trials < 1:
        raise ValueError("trials must be >= 1")
    chains = PROTOCOLS[experiment](tuple(controllers), trials, seed, settings)
    overrides = {k: v for k, v in (("ccmpc_params", settings.ccmpc_params), ("engine", settings.engine))
                 if v != getattr(PAPER, k)}
    if overrides:
        chains = [[[dataclasses.replace(spec, **overrides) for spec in stage] for stage in chain]
                  for chain in chains]
    return chains


def trial_succeeded(spec: TrialSpec, result: dict) -> bool:
    """Whether a finished trial passed its level (decides if its chain goes on).

    ``result`` holds the trial metrics (``go2_bringup.experiments.analysis``)."""
    if result.get("status") != "ok" or result.get("fell", True):
        return False
    if spec.experiment in ("terrain", "payload", "biased_payload"):
        return walked_the_level(spec, result)
    return True


def walked_the_level(spec: TrialSpec, result: dict) -> bool:
    """The walking criterion for a terrain or payload level, from the summary's drift
    figures over the whole locomotion window: progress along the start heading at
    least ``WALKING_MIN_SPEED_FRACTION`` of the commanded distance, and the final
    heading within ``WALKING_MAX_HEADING_DEG``."""
    progress, heading = result.get("progress_m"), result.get("heading_drift_deg")
    if progress is None or heading is None:
        return False
    walked_s = spec.duration_s - LOCOMOTION_START_S
    wanted = WALKING_MIN_SPEED_FRACTION * spec.cmd_vel[0] * walked_s
    return progress >= wanted and abs(heading) <= WALKING_MAX_HEADING_DEG


def stage_passed(spec_results: list[tuple[TrialSpec, dict]]) -> bool:
    """A stage passes when at least one of its trials succeeded (payload: success rate > 0)."""
    return any(trial_succeeded(spec, result) for spec, result in spec_results)
