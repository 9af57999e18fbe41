"""Parameters of the bridge node (``config/sim_bridge_node.yaml``) and their mapping to the simulator.

Every field is a ROS parameter of the same name (``ros2 run sim_bridge_node
sim_bridge_node --ros-args -p mode:=realtime``).  ROS parameters cannot be
None, so "off" is written as 0 where noted.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Literal

from go2_common.constants import JOINT_DAMPING
from go2_common.scenario import ScenarioError, parse_scenario
from go2_common.scene import SceneConfig, TerrainConfig
from sim_bridge_node.backend import NoiseConfig, SimulatorConfig
from sim_bridge_node.engines import ENGINE_PHYSICS_DT, ENGINES, PYBULLET_CANNOT


@dataclasses.dataclass
class BridgeConfig:
    #: ``lockstep``: advance a tick only when the /lowcmd for it has arrived (deterministic);
    #: ``realtime``: pace physics to the wall clock and use the latest command.
    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: The motor interface it emulates: ``go2`` (go2_msgs LowState / LowCmd with header
    #: stamp and tick, and /clock: the stack's simulation interface) or ``unitree`` (the
    #: Go2's own unitree_go messages on rt/lowstate and rt/lowcmd, as the robot and
    #: Unitree's simulator speak them: CRC-checked commands, realtime only, no /clock;
    #: go2_common.unitree_interface).
    interface: Literal["go2", "unitree"] = "go2"
    #: The physics engine behind the interface (``backend.SimBackend``): ``mujoco`` (the
    #: project's MJCF, ``go2_common/model/go2.xml``) or ``pybullet`` (the URDF generated from
    #: it, ``go2.urdf``; what differs and what it cannot do -- ``render_path``, ``viewer``:
    #: docs/pybullet.md).  Same messages, lockstep / realtime behaviour and motor law.
    engine: Literal["mujoco", "pybullet"] = "mujoco"
    #: Physics step, s (0.002 or 0.001; 0: the engine's, ``ENGINE_PHYSICS_DT``: MuJoCo
    #: 0.002, PyBullet 0.001, the only one it runs at); the motor PD law is recomputed
    #: every step.
    physics_dt: float = 0.0
    #: Initial pose: ``lying`` (the robot stands up from the ground), ``standing`` or ``dropped``.
    initial_pose: Literal["lying", "standing", "dropped"] = "lying"
    #: Scenario in the bringup grammar (go2_common.scenario), e.g.
    #: ``uneven:h=0.04,seed=1+push:fx=50,t=5,dur=0.2``; terrain is built at start,
    #: pushes and payloads are applied at their sim times.
    scenario: str = "flat"
    #: Ground friction when the scenario does not set one.
    friction: float = 1.0
    #: Seed of sensor noise (and of uneven terrain when the scenario gives none).
    seed: int = 0
    #: Sensor noise on/off; the standard deviations below apply when on.
    sensor_noise: bool = False
    joint_pos_noise_std: float = 0.0005  #: rad
    joint_vel_noise_std: float = 0.02  #: rad/s
    gyro_noise_std: float = 0.005  #: rad/s
    acc_noise_std: float = 0.05  #: m/s^2
    #: With sensor noise: std of the gyro / accelerometer bias, drawn once per run from the seed.
    gyro_bias_std: float = 0.005  #: rad/s
    acc_bias_std: float = 0.05  #: m/s^2
    #: Without a valid /lowcmd for this long (sim time) the motors go to damping, s (0: never).
    command_timeout_s: float = 0.1
    #: kd of damping mode, N m s/rad.
    damping_kd: float = 5.0
    #: Lockstep: wall time to wait for the /lowcmd of a tick before reporting the
    #: timeout and stepping with the held command, s.
    lockstep_timeout_s: float = 2.0
    #: Lockstep: after this many ticks in a row without their /lowcmd the stack is taken
    #: to have stopped answering (a node hung or gone): the bridge logs it and exits
    #: with code 3, so a run fails in seconds instead of crawling on at one tick per
    #: ``lockstep_timeout_s`` (0: never give up).
    lockstep_max_consecutive_timeouts: int = 10
    #: Lockstep: before the first /lowcmd arrives the bridge republishes tick 0 at this
    #: wall period (discovery), s; it never steps before a controller answers.
    startup_republish_s: float = 0.5
    #: Realtime: target real-time factor (1.0 = wall clock).
    realtime_factor: float = 1.0
    #: Realtime: when a step starts more than this many ticks behind the wall clock (the
    #: bridge was held up: a DDS write blocked, the CPU was taken), the lost wall time is
    #: given up and pacing restarts from now, instead of stepping back-to-back until the
    #: schedule is met again: a fast-forward that no controller could follow, each of its
    #: ticks a deadline miss.  The lost time shows as ``resyncs`` / ``lost_ticks`` and a
    #: real-time factor below 1.
    realtime_max_lag_ticks: int = 5
    #: Stop after this much sim time, s (0: run until shut down).
    duration_s: float = 0.0
    #: Publish /sim/ground_truth every this many ticks (1 = 500 Hz).
    ground_truth_every: int = 1
    #: Publish /clock every this many ticks (1 = 500 Hz).  The controllers take their
    #: time from message stamps; /clock only sets the ROS time of the nodes (logs,
    #: ``ros2 bag record --use-sim-time``), and every message costs CPU in each node.
    clock_every: int = 1
    #: Offscreen video of the run (mp4 path; "" = none).  Needs MUJOCO_GL=osmesa or egl.
    render_path: str = ""
    render_fps: float = 30.0
    render_width: int = 640
    render_height: int = 480
    #: Viscous damping of the leg joints, N m s/rad: the MJCF's 2 by default;
    #: ``scripts/unitree_sim.py`` gives its "robot" the Go2's (``constants.ROBOT_JOINT_DAMPING``).
    joint_damping: float = JOINT_DAMPING
    #: Show the simulation live in MuJoCo's passive viewer (a window: needs a display).
    viewer: bool = False
    #: Frames per wall second the viewer is given.
    viewer_fps: float = 30.0

    def __post_init__(self) -> None:
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {self.engine!r}")
        if self.physics_dt not in (0.0, 0.001, 0.002):
            raise ValueError(f"physics_dt must be 0.001 or 0.002 (0: the engine's), got {self.physics_dt}")
        if self.engine == "pybullet":
            if self.physics_dt not in (0.0, ENGINE_PHYSICS_DT["pybullet"]):
                raise ValueError(f"engine pybullet runs at physics_dt {ENGINE_PHYSICS_DT['pybullet']} s only "
                                 "(no joint armature: damping oscillates at 0.002 s; docs/pybullet.md)")
            used = [f"{name} ({needs})" for name, _, needs in PYBULLET_CANNOT if getattr(self, name)]
            if used:
                raise ValueError(f"engine pybullet cannot do {', '.join(used)}: use engine mujoco")
        for name in ("friction", "lockstep_timeout_s", "startup_republish_s", "realtime_factor",
                     "render_fps", "viewer_fps"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("command_timeout_s", "duration_s"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0 (0 = off), got {getattr(self, name)}")
        if self.lockstep_max_consecutive_timeouts < 0:
            raise ValueError("lockstep_max_consecutive_timeouts must be >= 0 (0 = never)")
        if not (math.isfinite(self.joint_damping) and self.joint_damping >= 0):
            raise ValueError(f"joint_damping must be finite and >= 0, got {self.joint_damping}")
        if self.realtime_max_lag_ticks < 1:
            raise ValueError("realtime_max_lag_ticks must be >= 1")
        if self.ground_truth_every < 1:
            raise ValueError("ground_truth_every must be >= 1")
        if self.clock_every < 1:
            raise ValueError("clock_every must be >= 1")
        if self.interface == "unitree" and self.mode != "realtime":
            raise ValueError("interface 'unitree' needs mode 'realtime' (its messages carry no "
                             "tick to step in lockstep with)")
        try:
            parse_scenario(self.scenario)
        except ScenarioError as exc:
            raise ValueError(f"scenario: {exc}") from None


def physics_step_s(cfg: BridgeConfig) -> float:
    """The physics step ``cfg`` runs at, s (``physics_dt``, or the engine's where it is 0)."""
    return cfg.physics_dt or ENGINE_PHYSICS_DT[cfg.engine]


def simulator_config(cfg: BridgeConfig) -> SimulatorConfig:
    """The simulator configuration of a bridge configuration (terrain from the scenario)."""
    scenario = parse_scenario(cfg.scenario)
    terrain = TerrainConfig(
        kind=scenario.terrain,
        friction=scenario.friction if scenario.friction is not None else cfg.friction,
        uneven_height_range_m=scenario.uneven_height_m if scenario.terrain == "uneven" else 0.05,
        uneven_seed=scenario.uneven_seed if scenario.terrain == "uneven" else cfg.seed,
        slope_deg=scenario.slope_deg if scenario.terrain == "slope" else 10.0,
    )
    noise = NoiseConfig()
    if cfg.sensor_noise:
        noise = NoiseConfig(joint_pos_std=cfg.joint_pos_noise_std, joint_vel_std=cfg.joint_vel_noise_std,
                            gyro_std=cfg.gyro_noise_std, acc_std=cfg.acc_noise_std,
                            gyro_bias_std=cfg.gyro_bias_std, acc_bias_std=cfg.acc_bias_std)
    return SimulatorConfig(
        scene=SceneConfig(terrain=terrain, physics_dt=physics_step_s(cfg),
                          joint_damping=(scenario.joint_damping if scenario.joint_damping is not None
                                         else cfg.joint_damping)),
        damping_kd=cfg.damping_kd,
        command_timeout_s=cfg.command_timeout_s if cfg.command_timeout_s > 0 else None,
        initial_yaw_rad=math.radians(scenario.initial_yaw_deg),
        motor_strength=scenario.motor_strength,
        noise=noise,
        seed=cfg.seed,
    )
