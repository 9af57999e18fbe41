"""Parameters of the policy node (importable without rclpy; see node.py for the behaviour)."""

from __future__ import annotations

import dataclasses
from typing import Literal

from go2_common.names import POLICY_INPUT_LOWSTATE, POLICY_INPUT_MPC_OUTPUT


@dataclasses.dataclass
class PolicyNodeConfig:
    #: ``lockstep``: wait for the MPC output due at each policy tick (bridge-owned time);
    #: ``realtime``: use the newest inputs, publish nothing until they are present and valid.
    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: Trained policy to load: ``policies/<policy>/policy.pt`` (ours | baseline | baseline_dr).
    policy: str = "ours"
    #: Explicit TorchScript file (overrides ``policy``).
    policy_path: str = ""
    #: A policy tick every this many LowState ticks (50 Hz at 500 Hz).
    policy_period_ticks: int = 10
    #: The observation of tick k uses the MPC output of tick k - this (it solves in parallel).
    mpc_latency_ticks: int = 1
    #: Lockstep: wall time to wait for the due MPC output before going on with the newest, s.
    input_timeout_s: float = 2.0
    #: Lockstep, first tick: wall time to wait until an MPC output has reached this node
    #: (its subscription is matched) before answering anyway, s.
    first_tick_timeout_s: float = 60.0
    #: Realtime: the newest MPC output may be at most this many ticks older than the due one.
    max_mpc_age_ticks: int = 10
    #: Log the inference time statistics every this many wall seconds (0: never).
    timing_log_period_s: float = 10.0
    #: Where the LowStates of the policy ticks come from: by default the LLC's relay of them
    #: at the policy's rate (state_estimator_node TimingConfig.relay_policy_inputs); "/lowstate"
    #: takes every one from the bridge (500 Hz, of which 1 in policy_period_ticks is used).
    lowstate_topic: str = POLICY_INPUT_LOWSTATE
    #: ... and the MPC outputs: the relay, or "/ccmpc/output" (500 Hz).
    mpc_output_topic: str = POLICY_INPUT_MPC_OUTPUT

    def __post_init__(self) -> None:
        if self.policy_period_ticks < 1 or self.mpc_latency_ticks < 1:
            raise ValueError("policy_period_ticks and mpc_latency_ticks must be >= 1")
        if not self.input_timeout_s > 0 or not self.first_tick_timeout_s > 0 or self.max_mpc_age_ticks < 0:
            raise ValueError("input_timeout_s and first_tick_timeout_s must be > 0 and max_mpc_age_ticks >= 0")
