"""``ControlCore``: the 500 Hz main control thread without ROS (estimator + safety + LLC).

The node feeds messages converted to ``data`` records and publishes what comes
back::

    core = ControlCore(config)
    core.on_mpc_output(mpc)          # /ccmpc/output  -> True if accepted
    core.on_policy_action(action)    # /policy/action -> True if accepted
    out = core.control_tick(lowstate)   # /lowstate: estimate + command of this tick
    publish(out.estimate)            # /state_estimate (None if the LowState was rejected)
    publish(out.command)             # /lowcmd
    for tr in core.safety.pop_transitions(): log / publish

``control_tick`` = ``on_lowstate`` (validate, estimate) + ``step(stamp)`` (state
machine, command).  A realtime node may instead call ``on_lowstate`` from the
subscription and ``step(now)`` from its timer.  Nothing here raises on bad input.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

from go2_common.types import LowStateData, MotorCommand, MpcOutputData, PolicyActionData

from state_estimator_node.config import StateEstimatorConfig
from state_estimator_node.estimator import EstimatorOutput, StateEstimator
from state_estimator_node.safety import SafetyState, SafetyStateMachine


@dataclasses.dataclass
class ControlOutput:
    command: MotorCommand
    estimate: EstimatorOutput | None  #: None when this tick's LowState was rejected
    state: SafetyState
    lowstate_accepted: bool


class ControlCore:
    """Estimator + safety state machine + LLC for one robot."""

    def __init__(self, config: StateEstimatorConfig | None = None, mpc_latency_ticks: int | None = None):
        """``mpc_latency_ticks``: the node's ``TimingConfig.mpc_latency_ticks``, the age of an
        MPC output on time (later ones are shifted along their plan); None: never shifted."""
        self.config = config if config is not None else StateEstimatorConfig()
        self.estimator = StateEstimator(self.config.kalman, self.config.contact)
        self.safety = SafetyStateMachine(self.config.safety, self.config.llc, mpc_latency_ticks)

    @property
    def state(self) -> SafetyState:
        return self.safety.state

    def reset(self) -> None:
        """Forget inputs and the estimate (e.g. the simulation restarted); the state is kept."""
        self.safety.reset_inputs()
        self.estimator.reset()

    def on_lowstate(self, msg: LowStateData) -> EstimatorOutput | None:
        """Validate a LowState and run the estimator; the estimate, or None if rejected."""
        return self.estimate_tick(msg)[1]

    def estimate_tick(self, msg: LowStateData) -> tuple[bool, EstimatorOutput | None]:
        """The first half of ``control_tick``: validate ``msg`` and run the estimator;
        (whether ``msg`` was accepted, its estimate or None)."""
        if not self.safety.on_lowstate(msg):
            return False, None
        mpc = self.safety.fresh_mpc()
        try:
            est = self.estimator.update(
                msg,
                None if mpc is None else mpc.contact,
                None if mpc is None else mpc.phase_time_left,
            )
        except Exception as exc:  # noqa: BLE001 -- never let the control loop die
            self.estimator.reset()
            self.safety.report_fault(f"estimator error: {exc!r}")
            return True, None
        if self.estimator.diverged:
            self.safety.report_fault("estimator diverged (non-finite state); re-initialising")
            return True, None
        self.safety.on_estimate(est)
        # The controllers learn of the start of locomotion with the estimate they solve for
        # (as of the state machine's last tick), not from /controller/status on the wall clock.
        est.locomotion_since = self.safety.locomotion_since
        return True, est

    def on_mpc_output(self, msg: MpcOutputData) -> bool:
        return self.safety.on_mpc_output(msg)

    def on_policy_action(self, msg: PolicyActionData) -> bool:
        return self.safety.on_policy_action(msg)

    def step(self, t: float) -> MotorCommand:
        """State machine + command at sim time t, s."""
        return self.safety.tick(t)

    def control_tick(self, msg: LowStateData) -> ControlOutput:
        """One lockstep tick: LowState in, estimate and command out.

        The command carries the tick of ``msg`` when it is readable (even if the
        LowState was rejected), so a lockstep bridge always gets its answer.
        """
        accepted, est = self.estimate_tick(msg)
        return self.command_tick(msg, accepted, est)

    def command_tick(self, msg: LowStateData, accepted: bool, est: EstimatorOutput | None) -> ControlOutput:
        """The second half of ``control_tick``: the state machine and the command for ``msg``,
        whose estimate (``accepted``, ``est``) ``estimate_tick`` already made -- so a caller
        can send the estimate on before the command is computed."""
        stamp = getattr(msg, "stamp", None)
        t = float(stamp) if isinstance(stamp, numbers.Real) and math.isfinite(stamp) else self.safety._now
        cmd = self.step(t)
        tick = getattr(msg, "tick", None)
        if isinstance(tick, numbers.Integral) and not isinstance(tick, bool) and tick >= 0:
            cmd.tick = int(tick)
        return ControlOutput(cmd, est, self.safety.state, accepted)
