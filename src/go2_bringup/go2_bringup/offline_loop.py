"""The whole control stack in one process, without ROS: for tuning, studies and fast tests.

Same parts and the same timing as the lockstep ROS pipeline: per tick k the bridge's simulator produces LowState k; the estimator
+ LLC (``ControlCore``) answers with the LowCmd of tick k using the MPC output
of tick k - L (``TimingConfig.mpc_latency_ticks``); the CCMPC
(``CcmpcController``) solves for tick k from the estimate and LowState of k.
(Only tick 0 differs: there the ROS LLC waits for the MPC's answer to tick 0.)  The ROS run and this loop therefore compute the
same trajectory up to float32 rounding of the messages (LowState/LowCmd carry
float32, as on the robot; this loop rounds them the same way).

``mpc_pd`` only: the policy controllers need the policy node's observation
builder, which the ROS pipeline provides.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from go2_common import constants as C
from go2_common.heading import CommandRampConfig, ControllerCommand, HeadingConfig, LocomotionClock
from go2_common.kinematics import Go2Model
from go2_common.rotations import quaternion_to_rotation_matrix
from go2_common.scenario import Scenario, parse_scenario
from go2_common.types import LowStateData
from ccmpc_node.config import CcmpcConfig
from ccmpc_node.controller import BaseState, CcmpcController
from sim_bridge_node.backend import create_simulator, scenario_events
from sim_bridge_node.config import BridgeConfig, simulator_config
from state_estimator_node.config import StateEstimatorConfig, TimingConfig
from state_estimator_node.core import ControlCore


@dataclasses.dataclass
class LoopResult:
    """Per-tick series of an offline run (sim time ``t``, s)."""

    t: np.ndarray
    base_position: np.ndarray  #: (T, 3) ground truth, world
    base_velocity_body: np.ndarray  #: (T, 3) ground truth, body frame
    base_angular_velocity_body: np.ndarray  #: (T, 3)
    base_yaw: np.ndarray  #: (T,) ground truth, rad
    estimate_velocity_world: np.ndarray  #: (T, 3) (NaN before the first estimate)
    estimate_position: np.ndarray  #: (T, 3) estimated base position, world (NaN before the first)
    truth_velocity_world: np.ndarray  #: (T, 3)
    tau_ff: np.ndarray  #: (T, 12) of the MPC output used by the LLC
    states: list  #: controller state name per tick
    locomotion_start_s: float | None
    mpc_fallbacks: int


def _float32(state: LowStateData) -> LowStateData:
    """The LowState as it arrives through the float32 message."""
    for name in ("q", "dq", "ddq", "tau_est", "quaternion", "gyroscope", "accelerometer", "rpy",
                 "foot_force"):
        setattr(state, name, np.asarray(getattr(state, name), dtype=np.float32).astype(float))
    return state


def run_offline(duration_s: float, command=(0.5, 0.0, 0.0), scenario: str | Scenario = "flat",
                ccmpc: CcmpcConfig | None = None, estimator: StateEstimatorConfig | None = None,
                seed: int = 0, heading: HeadingConfig | None = None,
                ramp: CommandRampConfig | None = None, engine: str = "mujoco") -> LoopResult:
    """Run ``mpc_pd`` from lying for ``duration_s`` of sim time; return the series.
    ``heading``, ``ramp``: the MPC node's heading hold and command ramp (defaults as the node);
    ``engine``: the bridge's physics engine (``BridgeConfig.engine``)."""
    spec = scenario if isinstance(scenario, str) else None
    bridge_cfg = BridgeConfig(scenario=spec or "flat", seed=seed, initial_pose="lying", engine=engine)
    sim = create_simulator(engine, simulator_config(bridge_cfg))
    sim.reset(seed, initial="lying")
    scen = parse_scenario(spec) if spec is not None else scenario
    events = scenario_events(sim, scen)

    est_cfg = estimator or StateEstimatorConfig()
    est_cfg.llc.controller = "mpc_pd"
    core = ControlCore(est_cfg)
    mpc = CcmpcController.from_model(ccmpc or CcmpcConfig(), Go2Model())
    command = np.asarray(command, dtype=float)
    rule = ControllerCommand(heading, ramp)
    locomotion = LocomotionClock()

    n = int(round(duration_s / C.CONTROL_DT))
    out = {k: [] for k in ("t", "p", "vb", "wb", "ve", "pe", "vw", "tau", "yaw")}
    latency = TimingConfig().mpc_latency_ticks
    states, fallbacks, pending_mpc, mpc_outputs = [], 0, None, {}
    for k in range(n):
        for event in events.pop(k, ()):
            event()
        state = _float32(sim.read_state())
        if k - latency in mpc_outputs:
            pending_mpc = mpc_outputs.pop(k - latency)
            core.on_mpc_output(pending_mpc)  # MPC output of tick k - L
        result = core.control_tick(state)
        sim.set_motor_command(result.command)
        pos, quat, lin, ang = sim.ground_truth()
        rot = quaternion_to_rotation_matrix(quat)
        est = result.estimate
        out["t"].append(state.stamp)
        out["p"].append(pos)
        out["vb"].append(rot.T @ lin)
        out["wb"].append(ang)
        out["yaw"].append(float(np.arctan2(rot[1, 0], rot[0, 0])))
        out["vw"].append(lin)
        out["ve"].append(est.linear_velocity_world if est is not None else np.full(3, np.nan))
        out["pe"].append(np.array(est.position) if est is not None else np.full(3, np.nan))
        out["tau"].append(np.zeros(12) if pending_mpc is None else np.asarray(pending_mpc.tau_ff))
        states.append(str(result.state))
        if est is not None:
            # As the MPC node: in LOCOMOTION from the start the estimate carries.
            locomotion.set(est.locomotion_since)
            shaped = rule.update(state.stamp, float(est.rpy[2]), command, locomotion(state.stamp))
            mpc_out = mpc.step(BaseState.from_estimate(est), state.q, shaped, state.stamp)
            fallbacks += int(mpc_out.status.is_fallback)
            mpc_outputs[state.tick] = mpc_out.to_record(state.tick, state.stamp)
            mpc_outputs[state.tick].command = shaped
        sim.step_tick()
    sim.close()
    start = next((out["t"][i] for i, s in enumerate(states) if s == "LOCOMOTION"), None)
    return LoopResult(t=np.array(out["t"]), base_position=np.array(out["p"]),
                      base_velocity_body=np.array(out["vb"]),
                      base_angular_velocity_body=np.array(out["wb"]), base_yaw=np.array(out["yaw"]),
                      estimate_velocity_world=np.array(out["ve"]),
                      estimate_position=np.array(out["pe"]),
                      truth_velocity_world=np.array(out["vw"]), tau_ff=np.array(out["tau"]),
                      states=states, locomotion_start_s=start, mpc_fallbacks=fallbacks)
