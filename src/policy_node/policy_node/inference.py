"""ROS-free core of the policy node: inputs -> observation -> network -> target joint positions.

``PolicyInference.step(lowstate, mpc_output)`` builds the observation
with THE builder of training (``observation.build_observation``, scales from the
policy's metadata), runs the TorchScript actor and maps its raw output to the
target joint positions with THE mapping of training (``action.py``).

Reference inputs come from the MPC output of the previous tick (``q_ref``,
``contact``, ``phase_time_left``), and so does the command (``command``: the MPC's,
after its ramp and heading hold).  Where there is none to use (tick 0, or an
output that is NOT_READY or holds NaN/inf) the reference is the default pose with
zero contacts and zero phase time left (``default_reference``) and the command is
zero: the robot is standing up then and the LLC is not in locomotion yet.

Never NaN out: a LowState with non-finite or malformed fields gives no
observation (``step`` reports why and returns the last good target), and a
non-finite network output is replaced by the last good target, or the default
pose before the first one; the previous-action input then keeps its last good
value.
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from go2_common import constants as C
from go2_common.types import MPC_STATUS_NOT_READY, LowStateData, MpcOutputData
from policy_node.action import action_to_joint_targets, clip_raw_action, default_joint_targets
from policy_node.observation import build_observation
from policy_node.policy_io import LoadedPolicy


@dataclasses.dataclass
class StepResult:
    target: np.ndarray  #: (12,) target joint positions a, rad (always finite)
    ok: bool  #: the target is this step's network output (False: a fallback)
    reason: str  #: why not ok ("" when ok)
    inference_time_ms: float  #: observation + network + mapping
    observation: np.ndarray | None = None  #: (65,) the observation used (None if none)
    used_mpc_reference: bool = False


def _finite_array(value, shape) -> np.ndarray | None:
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return None
    if a.shape != shape or not np.all(np.isfinite(a)):
        return None
    return a


def lowstate_problem(state: LowStateData) -> str:
    """Why a LowState cannot feed the observation ("" if it can)."""
    for name, shape in (("q", (12,)), ("dq", (12,)), ("quaternion", (4,)), ("gyroscope", (3,))):
        if _finite_array(getattr(state, name), shape) is None:
            return f"LowState {name} is malformed or not finite"
    if float(np.linalg.norm(np.asarray(state.quaternion, dtype=float))) < 1e-6:
        return "LowState quaternion is zero"
    return ""


def mpc_reference_problem(mpc: MpcOutputData | None) -> str:
    """Why an MPC output cannot give the reference ("" if it can)."""
    if mpc is None:
        return "no MPC output"
    if int(mpc.status) == MPC_STATUS_NOT_READY:
        return "MPC output NOT_READY"
    for name, shape in (("q_ref", (12,)), ("contact", (4,)), ("phase_time_left", (4,))):
        if _finite_array(getattr(mpc, name), shape) is None:
            return f"MPC {name} is malformed or not finite"
    return ""


def default_reference() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(q_ref, contact, phase_time_left) when no MPC reference is usable: default pose, zeros."""
    return C.DEFAULT_JOINT_POSITIONS.copy(), np.zeros(4), np.zeros(4)


class PolicyInference:
    """See the module docstring."""

    def __init__(self, policy: LoadedPolicy) -> None:
        self.policy = policy
        self.obs_config = policy.observation
        self.action_config = policy.action
        rng = policy.meta.get("command_range")
        self.command_low = np.array([r[0] for r in rng]) if rng else np.full(3, -np.inf)
        self.command_high = np.array([r[1] for r in rng]) if rng else np.full(3, np.inf)
        self.reset()

    def reset(self) -> None:
        self.previous_raw = np.zeros(C.NUM_JOINTS)
        self.last_good_target: np.ndarray | None = None
        self.stats = {"steps": 0, "fallbacks": 0, "nan_outputs": 0, "bad_lowstates": 0,
                      "default_references": 0}
        self._times_ms: list[float] = []

    def fallback_target(self) -> np.ndarray:
        return (self.last_good_target if self.last_good_target is not None else default_joint_targets()).copy()

    def clip_command(self, command) -> np.ndarray:
        """The command the policy sees: clipped to the training grid."""
        c = np.asarray(command, dtype=np.float64).reshape(3)
        return np.clip(c, self.command_low, self.command_high)

    def step(self, state: LowStateData, mpc: MpcOutputData | None) -> StepResult:
        t0 = time.perf_counter()
        self.stats["steps"] += 1
        problem = lowstate_problem(state)
        if problem:
            self.stats["bad_lowstates"] += 1
            self.stats["fallbacks"] += 1
            return StepResult(self.fallback_target(), False, problem, 1e3 * (time.perf_counter() - t0))
        used_mpc = not mpc_reference_problem(mpc)
        if used_mpc:
            q_ref, contact, ptl = mpc.q_ref, mpc.contact, mpc.phase_time_left
            command = np.zeros(3) if mpc.command is None else np.asarray(mpc.command, dtype=np.float64)
        else:
            q_ref, contact, ptl = default_reference()
            command = np.zeros(3)
            self.stats["default_references"] += 1
        command = np.nan_to_num(command, nan=0.0, posinf=0.0, neginf=0.0)
        obs = build_observation(state.gyroscope, state.quaternion, self.clip_command(command), state.q,
                                state.dq, self.previous_raw, q_ref, contact, ptl, config=self.obs_config)
        raw = self.policy(obs)
        if raw.shape != (C.NUM_JOINTS,) or not np.all(np.isfinite(raw)):
            self.stats["nan_outputs"] += 1
            self.stats["fallbacks"] += 1
            return StepResult(self.fallback_target(), False, "policy output is not finite",
                              1e3 * (time.perf_counter() - t0), obs, used_mpc)
        raw = clip_raw_action(raw, self.action_config)
        target = action_to_joint_targets(raw, self.action_config)
        self.previous_raw = raw
        self.last_good_target = target.copy()
        dt_ms = 1e3 * (time.perf_counter() - t0)
        self._times_ms.append(dt_ms)
        if len(self._times_ms) > 5000:
            del self._times_ms[:2500]
        return StepResult(target, True, "", dt_ms, obs, used_mpc)

    def timing_summary(self) -> dict[str, float]:
        """Median / p99 / max inference time of the recent good steps, ms."""
        if not self._times_ms:
            return {}
        t = np.asarray(self._times_ms)
        return {"median_ms": float(np.median(t)), "p99_ms": float(np.percentile(t, 99)), "max_ms": float(t.max())}
