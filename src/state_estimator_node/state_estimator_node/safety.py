"""Safety state machine of the main control thread (pure Python, no ROS).

States and commands (12 motors, motor order)::

    PASSIVE     kp = 0, kd = damping_kd, tau = 0          (start; joints only damped)
    STAND_UP    q = q0 + s(tau) (q_default - q0), kp/kd = stand gains, tau = 0,
                s = 3 tau^2 - 2 tau^3 (smoothstep), tau = (t - t_entry) / stand_up_duration_s,
                q0 = measured joint positions at entry, q_default = DEFAULT_JOINT_POSITIONS
    HOLD        q = q_default, stand gains, tau = 0       (standing, waiting for inputs)
    LOCOMOTION  the LLC command (``llc.LowLevelController``)
    DAMPING     as PASSIVE, latched until ``request_reset()``

Transitions (each recorded as ``Transition(time, from_state, to_state, reason,
tick)``; ``transitions`` keeps the last ``transition_log_size``,
``pop_transitions()`` returns those not yet popped, for the node to log/publish)::

    PASSIVE    -> STAND_UP    request_stand_up(), or auto after passive_duration_s (needs a LowState)
    STAND_UP   -> HOLD        interpolation finished
    HOLD       -> LOCOMOTION  request_locomotion() or auto after hold_duration_s, once the
                              inputs the variant needs are fresh
    LOCOMOTION -> STAND_UP    request_stand_up() (interpolate back to the default pose)
    any active -> DAMPING     fall (projected gravity z > fall_projected_gravity_z; base height
                              < fall_min_base_height_m in HOLD/LOCOMOTION), a joint faster
                              than max_joint_velocity, stale MPC output
                              or policy action in LOCOMOTION (age in ticks > max; a policy
                              action older than policy_fallback_age_ticks is first replaced
                              by the MPC's q_ref, see policy_fallback), stale
                              LowState (> max_lowstate_age_s at tick(t)), invalid input
                              (if damp_on_invalid_input), request_damping()
    DAMPING    -> PASSIVE     request_reset(), unless the e-stop is latched

``request_e_stop()`` damps like ``request_damping()`` and latches: until ``rearm()``,
reset and stand-up requests are refused (they return the reason).  Re-arming leaves the
robot in DAMPING; a reset then starts over from PASSIVE.

("active" = STAND_UP, HOLD, LOCOMOTION; request_damping() works from PASSIVE too.)

Inputs arrive through ``on_lowstate``, ``on_mpc_output``, ``on_policy_action``
(each returns True if accepted) and ``on_estimate``; ``tick(t)`` evaluates the
transitions and returns the ``MotorCommand`` for the latest LowState.  Invalid
inputs -- non-numeric, wrong sizes, NaN/inf, a bad quaternion, an MPC output
marked not ready, out-of-order or duplicate ticks -- are rejected with a reason,
counted in ``rejection_counts`` (key ``"<source>.<kind>"``) and kept in
``rejections``; nothing here raises on bad input.  All transitions happen inside
``tick(t)``.
"""

from __future__ import annotations

import collections
import dataclasses
import enum
import math
import numbers
from typing import NamedTuple

import numpy as np

from go2_common.constants import CONTROL_DT, DEFAULT_JOINT_POSITIONS, NUM_JOINTS, NUM_LEGS
from go2_common.types import (
    MOTOR_MODE_SERVO,
    MPC_STATUS_NOT_READY,
    EstimatedStateData,
    LowStateData,
    MotorCommand,
    MpcOutputData,
    PolicyActionData,
)

from state_estimator_node.config import LLCConfig, SafetyConfig
from state_estimator_node.llc import LowLevelController


class SafetyState(str, enum.Enum):
    PASSIVE = "PASSIVE"
    STAND_UP = "STAND_UP"
    HOLD = "HOLD"
    LOCOMOTION = "LOCOMOTION"
    DAMPING = "DAMPING"

    def __str__(self) -> str:  # "PASSIVE", not "SafetyState.PASSIVE"
        return self.value


_ACTIVE = (SafetyState.STAND_UP, SafetyState.HOLD, SafetyState.LOCOMOTION)
_SERVO = np.full(NUM_JOINTS, MOTOR_MODE_SERVO)


class Transition(NamedTuple):
    time: float  #: sim time of the tick(t) that made it, s
    from_state: SafetyState
    to_state: SafetyState
    reason: str
    tick: int | None  #: LowState tick at the time (None before the first LowState)


class Rejection(NamedTuple):
    time: float | None  #: stamp of the rejected message if readable, else None
    source: str  #: "lowstate", "mpc_output", "policy_action", "estimate", "tick"
    kind: str  #: "bad_type", "bad_size", "non_finite", "bad_quaternion", "out_of_order", ...
    reason: str


def smoothstep(s: float) -> float:
    """``3 s^2 - 2 s^3`` for s clipped to [0, 1] (zero slope at both ends)."""
    s = min(max(s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


class _Invalid(Exception):
    def __init__(self, kind: str, reason: str):
        super().__init__(reason)
        self.kind = kind
        self.reason = reason


def _array(value, size: int, name: str, optional: bool = False) -> np.ndarray | None:
    """float64 (size,) array of ``value`` (not yet checked for NaN/inf), or _Invalid."""
    if value is None:
        if optional:
            return None
        raise _Invalid("missing", f"{name} missing")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise _Invalid("bad_type", f"{name} is not numeric ({exc})") from None
    if arr.shape != (size,):
        raise _Invalid("bad_size", f"{name} has shape {arr.shape}, expected ({size},)")
    return arr


def _vectors(msg, specs: tuple[tuple[str, int, bool], ...]) -> list[np.ndarray | None]:
    """Sized float64 arrays of the fields ``(name, size, optional)`` of msg, all finite, or _Invalid.

    One NaN/inf check over all fields (the field is only looked for on failure).
    """
    arrays = [_array(getattr(msg, name, None), size, name, optional) for name, size, optional in specs]
    present = [a for a in arrays if a is not None]
    if present and not np.isfinite(np.concatenate(present)).all():
        bad = next(name for (name, _, _), a in zip(specs, arrays) if a is not None and not np.isfinite(a).all())
        raise _Invalid("non_finite", f"{bad} holds NaN/inf")
    return arrays


_LOWSTATE_FIELDS = (
    ("q", NUM_JOINTS, False),
    ("dq", NUM_JOINTS, False),
    ("quaternion", 4, False),
    ("gyroscope", 3, False),
    ("accelerometer", 3, False),
    ("foot_force", NUM_LEGS, True),
)
_MPC_FIELDS = (
    ("tau_ff", NUM_JOINTS, False),
    ("q_ref", NUM_JOINTS, False),
    ("contact", NUM_LEGS, True),
    ("phase_time_left", NUM_LEGS, True),
    ("dq_ref", NUM_JOINTS, True),
)
_POLICY_FIELDS = (("action", NUM_JOINTS, False),)


def _tick_of(msg) -> int:
    tick = getattr(msg, "tick", None)
    if isinstance(tick, bool) or not isinstance(tick, numbers.Integral):
        if isinstance(tick, float) and math.isfinite(tick) and tick == int(tick):
            tick = int(tick)
        else:
            raise _Invalid("bad_tick", f"tick {tick!r} is not an integer")
    tick = int(tick)
    if tick < 0:
        raise _Invalid("bad_tick", f"tick {tick} is negative")
    return tick


def _stamp_of(msg) -> float:
    stamp = getattr(msg, "stamp", None)
    try:
        stamp = float(stamp)
    except (TypeError, ValueError):
        raise _Invalid("bad_stamp", f"stamp {stamp!r} is not a number") from None
    if not math.isfinite(stamp):
        raise _Invalid("bad_stamp", f"stamp {stamp!r} is not finite")
    return stamp


def _check_order(tick: int, last: int | None) -> None:
    if last is None:
        return
    if tick == last:
        raise _Invalid("duplicate", f"duplicate tick {tick}")
    if tick < last:
        raise _Invalid("out_of_order", f"tick {tick} older than the last accepted tick {last}")


@dataclasses.dataclass
class _LowState:
    tick: int
    stamp: float
    q: np.ndarray
    gravity_z: float
    max_abs_dq: float = 0.0  #: largest |joint velocity|, rad/s


@dataclasses.dataclass
class _Mpc:
    tick: int
    stamp: float
    tau_ff: np.ndarray
    q_ref: np.ndarray
    contact: np.ndarray | None
    phase_time_left: np.ndarray | None
    dq_ref: np.ndarray | None = None


@dataclasses.dataclass
class _Policy:
    tick: int
    stamp: float
    action: np.ndarray


class SafetyStateMachine:
    """PASSIVE -> STAND_UP -> HOLD -> LOCOMOTION, DAMPING on faults; owns the LLC."""

    def __init__(self, config: SafetyConfig | None = None, llc_config: LLCConfig | None = None,
                 mpc_latency_ticks: int | None = None):
        """``mpc_latency_ticks``: the age of an MPC output that is on time (the node's
        ``TimingConfig.mpc_latency_ticks``); an older one is shifted along its plan by the
        extra ticks (``mpc_now``).  None: outputs are used as they came."""
        self.config = config if config is not None else SafetyConfig()
        self.mpc_latency_ticks = mpc_latency_ticks
        self.llc = LowLevelController(llc_config)
        n = self.config.transition_log_size
        self.transitions: collections.deque[Transition] = collections.deque(maxlen=n)
        self._new_transitions: collections.deque[Transition] = collections.deque(maxlen=n)
        self.rejections: collections.deque[Rejection] = collections.deque(maxlen=n)
        self._new_rejections: collections.deque[Rejection] = collections.deque(maxlen=n)
        self.rejection_counts: collections.Counter[str] = collections.Counter()
        self._zeros = np.zeros(NUM_JOINTS)
        self.reset_inputs()
        self.state = SafetyState.PASSIVE
        self._state_since: float | None = None
        self._stand_q0 = DEFAULT_JOINT_POSITIONS.copy()
        self._stand_t0 = 0.0
        self._requests: list[tuple[str, str]] = []
        self._fault: str | None = None
        self._now: float = 0.0
        #: The e-stop's reason while it is latched (``request_e_stop`` .. ``rearm``), else None.
        self.e_stop: str | None = None
        #: Commands sent with the MPC's q_ref in place of a late policy action (``policy_fallback``).
        self.policy_fallback_ticks = 0
        #: Commands sent from an MPC output shifted along its plan because it came late (``mpc_now``).
        self.mpc_shifted_ticks = 0

    def reset_inputs(self) -> None:
        """Forget every input (e.g. after a simulation reset that restarts ticks at 0)."""
        self.lowstate: _LowState | None = None
        self.mpc: _Mpc | None = None
        self.policy: _Policy | None = None
        self._base_height: float | None = None

    # ------------------------------------------------------------------ properties
    @property
    def variant(self) -> str:
        return self.llc.variant

    @property
    def needs_policy(self) -> bool:
        return self.llc.needs_policy

    @property
    def needs_mpc(self) -> bool:
        return self.llc.uses_mpc or self.config.mpc_required_for_baseline

    @property
    def locomotion_since(self) -> float:
        """Sim time of the transition into LOCOMOTION, s; NaN in any other state."""
        if self.state is SafetyState.LOCOMOTION and self._state_since is not None:
            return float(self._state_since)
        return math.nan

    @property
    def current_tick(self) -> int | None:
        return None if self.lowstate is None else self.lowstate.tick

    def mpc_age_ticks(self) -> int | None:
        if self.mpc is None or self.lowstate is None:
            return None
        return max(self.lowstate.tick - self.mpc.tick, 0)

    def policy_age_ticks(self) -> int | None:
        if self.policy is None or self.lowstate is None:
            return None
        return max(self.lowstate.tick - self.policy.tick, 0)

    def fresh_mpc(self) -> _Mpc | None:
        """The latest accepted MPC output if its age is within ``max_mpc_age_ticks``."""
        age = self.mpc_age_ticks()
        return self.mpc if age is not None and age <= self.config.max_mpc_age_ticks else None

    # ------------------------------------------------------------------ inputs
    def _reject(self, source: str, kind: str, reason: str, stamp: float | None, counts_as_fault: bool) -> bool:
        rej = Rejection(stamp, source, kind, f"{source}: {reason}")
        self.rejections.append(rej)
        self._new_rejections.append(rej)
        self.rejection_counts[f"{source}.{kind}"] += 1
        if counts_as_fault and self._fault is None:
            self._fault = f"invalid input: {rej.reason}"
        return False

    def _reject_invalid(self, source: str, msg, exc: _Invalid) -> bool:
        stamp = getattr(msg, "stamp", None)
        stamp = float(stamp) if isinstance(stamp, (int, float)) and math.isfinite(stamp) else None
        if exc.kind in ("duplicate", "out_of_order"):
            fault = self.config.damp_on_out_of_order
        elif exc.kind == "not_ready":
            fault = False
        else:
            fault = self.config.damp_on_invalid_input
        return self._reject(source, exc.kind, exc.reason, stamp, fault)

    def on_lowstate(self, msg: LowStateData) -> bool:
        """Validate and store a LowState; True if accepted."""
        try:
            tick = _tick_of(msg)
            stamp = _stamp_of(msg)
            _check_order(tick, None if self.lowstate is None else self.lowstate.tick)
            q, dq, quat, _, _, _ = _vectors(msg, _LOWSTATE_FIELDS)
            n2 = float(quat @ quat)
            tol = self.config.quaternion_norm_tolerance
            if not (1.0 - tol) ** 2 <= n2 <= (1.0 + tol) ** 2:
                raise _Invalid("bad_quaternion", f"quaternion norm {math.sqrt(n2):.4g} is not ~1")
        except _Invalid as exc:
            return self._reject_invalid("lowstate", msg, exc)
        w, x, y, z = quat
        gravity_z = -1.0 + 2.0 * (x * x + y * y) / n2
        self.lowstate = _LowState(tick, stamp, q.copy(), float(gravity_z), float(np.abs(dq).max()))
        return True

    def on_mpc_output(self, msg: MpcOutputData) -> bool:
        """Validate and store an MPC output; True if accepted."""
        try:
            tick = _tick_of(msg)
            stamp = _stamp_of(msg)
            status = getattr(msg, "status", 0)
            if status == MPC_STATUS_NOT_READY:
                raise _Invalid("not_ready", f"MPC output of tick {tick} is marked not ready")
            _check_order(tick, None if self.mpc is None else self.mpc.tick)
            tau_ff, q_ref, contact, ptl, dq_ref = _vectors(msg, _MPC_FIELDS)
        except _Invalid as exc:
            return self._reject_invalid("mpc_output", msg, exc)
        self.mpc = _Mpc(
            tick,
            stamp,
            tau_ff.copy(),
            q_ref.copy(),
            None if contact is None else contact.copy(),
            None if ptl is None else ptl.copy(),
            None if dq_ref is None else dq_ref.copy(),
        )
        return True

    def on_policy_action(self, msg: PolicyActionData) -> bool:
        """Validate and store a policy action; True if accepted."""
        try:
            tick = _tick_of(msg)
            stamp = _stamp_of(msg)
            _check_order(tick, None if self.policy is None else self.policy.tick)
            (action,) = _vectors(msg, _POLICY_FIELDS)
        except _Invalid as exc:
            return self._reject_invalid("policy_action", msg, exc)
        self.policy = _Policy(tick, stamp, action.copy())
        return True

    def on_estimate(self, est: EstimatedStateData | None, base_height: float | None = None) -> None:
        """Use the estimator's base height for the fall check (missing or non-finite: a fault).

        ``base_height`` (m) defaults to ``est.base_height`` (``estimator.EstimatorOutput``).
        """
        height = base_height if base_height is not None else getattr(est, "base_height", None)
        if height is None or not math.isfinite(height):
            self._base_height = None
            self._reject(
                "estimate", "non_finite", "estimate is missing or non-finite", None, self.config.damp_on_invalid_input
            )
            return
        self._base_height = float(height)

    def report_fault(self, reason: str) -> None:
        """An external fault (e.g. estimator divergence): DAMPING at the next tick if active."""
        if self._fault is None:
            self._fault = reason

    # ------------------------------------------------------------------ requests
    def request_stand_up(self) -> str | None:
        """PASSIVE (or HOLD/LOCOMOTION) -> STAND_UP at the next tick; the reason it is
        refused (e-stop latched), else None."""
        if self.e_stop is not None:
            return f"e-stop latched ({self.e_stop}): rearm first"
        self._requests.append(("stand_up", "stand-up requested"))
        return None

    def request_locomotion(self) -> None:
        """HOLD -> LOCOMOTION at the next tick at which the inputs are fresh."""
        self._requests.append(("locomotion", "locomotion requested"))

    def request_damping(self, reason: str = "damping requested") -> None:
        """Any state -> DAMPING at the next tick."""
        self._requests.append(("damping", reason))

    def request_reset(self) -> str | None:
        """DAMPING -> PASSIVE at the next tick; the reason it is refused (e-stop latched),
        else None."""
        if self.e_stop is not None:
            return f"e-stop latched ({self.e_stop}): rearm first"
        self._requests.append(("reset", "reset requested"))
        return None

    def request_e_stop(self, reason: str = "e-stop") -> None:
        """DAMPING at the next tick, latched until ``rearm()``."""
        self.e_stop = reason
        self._requests.append(("damping", reason))

    def rearm(self) -> bool:
        """Release a latched e-stop (the robot stays in DAMPING); False if none was latched."""
        latched, self.e_stop = self.e_stop is not None, None
        return latched

    # ------------------------------------------------------------------ events
    def pop_transitions(self) -> list[Transition]:
        """Transitions since the last call (oldest first)."""
        out = list(self._new_transitions)
        self._new_transitions.clear()
        return out

    def pop_rejections(self) -> list[Rejection]:
        """Rejected inputs since the last call (oldest first)."""
        out = list(self._new_rejections)
        self._new_rejections.clear()
        return out

    def _go(self, to: SafetyState, reason: str, t: float) -> None:
        tr = Transition(t, self.state, to, reason, self.current_tick)
        self.transitions.append(tr)
        self._new_transitions.append(tr)
        self.state = to
        self._state_since = t
        if to is SafetyState.STAND_UP:
            self._stand_t0 = t
            self._stand_q0 = self.lowstate.q.copy() if self.lowstate is not None else DEFAULT_JOINT_POSITIONS.copy()

    # ------------------------------------------------------------------ tick
    def _locomotion_inputs_problem(self) -> str | None:
        cfg = self.config
        if self.lowstate is None:
            return "no LowState"
        if self.needs_mpc:
            if self.mpc is None:
                return "no MPC output"
            age = self.mpc_age_ticks()
            if age > cfg.max_mpc_age_ticks:
                return f"MPC output stale: age {age} ticks > {cfg.max_mpc_age_ticks}"
        if self.needs_policy:
            if self.policy is None:
                return "no policy action"
            age = self.policy_age_ticks()
            if age > cfg.max_policy_age_ticks:
                return f"policy action stale: age {age} ticks > {cfg.max_policy_age_ticks}"
            if age > cfg.policy_fallback_age_ticks and self.fresh_mpc() is None:
                return (f"policy action stale: age {age} ticks > {cfg.policy_fallback_age_ticks} "
                        "and no fresh MPC output to fall back on")
        return None

    def mpc_now(self) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """``(tau_ff, q_ref, dq_ref)`` of the latest MPC output for the current tick.

        An output older than ``mpc_latency_ticks`` (late) is moved along its plan by the
        extra ``d`` ticks: ``q_ref + dq_ref d dt``, and no feed-forward for a stance leg
        whose stance ends within ``d dt`` (``phase_time_left``): it is lifting off by now.
        The MPC's outputs carry no more of the plan than that first step."""
        mpc = self.mpc
        age = self.mpc_age_ticks()
        extra = 0 if self.mpc_latency_ticks is None or age is None else age - self.mpc_latency_ticks
        if extra <= 0:
            return mpc.tau_ff, mpc.q_ref, mpc.dq_ref
        self.mpc_shifted_ticks += 1
        shift_s = extra * CONTROL_DT
        q_ref = mpc.q_ref if mpc.dq_ref is None else mpc.q_ref + shift_s * mpc.dq_ref
        tau_ff = mpc.tau_ff
        if mpc.contact is not None and mpc.phase_time_left is not None:
            lifting = (mpc.contact > 0.5) & (mpc.phase_time_left <= shift_s)
            if lifting.any():
                tau_ff = tau_ff.reshape(NUM_LEGS, 3).copy()
                tau_ff[lifting] = 0.0
                tau_ff = tau_ff.reshape(NUM_JOINTS)
        return tau_ff, q_ref, mpc.dq_ref

    def policy_fallback(self) -> bool:
        """Whether the LLC replaces the policy's action by the MPC's q_ref now: the action is
        older than ``policy_fallback_age_ticks`` (and, in LOCOMOTION, within
        ``max_policy_age_ticks`` with a fresh MPC output, or it would be DAMPING)."""
        if not self.needs_policy:
            return False
        age = self.policy_age_ticks()
        return age is not None and age > self.config.policy_fallback_age_ticks

    def _fall_problem(self) -> str | None:
        cfg = self.config
        ls = self.lowstate
        if ls is not None and ls.gravity_z > cfg.fall_projected_gravity_z:
            return f"fall: projected gravity z {ls.gravity_z:.3f} > {cfg.fall_projected_gravity_z}"
        if self.state in (SafetyState.HOLD, SafetyState.LOCOMOTION) and self._base_height is not None:
            if self._base_height < cfg.fall_min_base_height_m:
                return f"fall: base height {self._base_height:.3f} m < {cfg.fall_min_base_height_m} m"
        return None

    def tick(self, t: float) -> MotorCommand:
        """Evaluate the transitions at sim time ``t`` (s) and return the command for the latest LowState."""
        try:
            t = float(t)
        except (TypeError, ValueError):
            t = float("nan")
        if not math.isfinite(t):
            self._reject("tick", "bad_time", f"tick time {t!r} is not finite; last time used", None, False)
            t = self._now
        self._now = t
        if self._state_since is None:
            self._state_since = t
        try:
            self._evaluate(t)
            return self._command(t)
        except Exception as exc:  # noqa: BLE001 -- the control loop must never die
            if self.state is not SafetyState.DAMPING:
                self._go(SafetyState.DAMPING, f"internal error: {exc!r}", t)
            return self._damping_command(t)

    def _evaluate(self, t: float) -> None:
        cfg = self.config
        requests, self._requests = self._requests, []
        fault, self._fault = self._fault, None
        state = self.state
        # 1. explicit requests that stop or reset
        for kind, reason in requests:
            if kind == "damping" and self.state is not SafetyState.DAMPING:
                self._go(SafetyState.DAMPING, reason, t)
                return
            if kind == "reset" and self.state is SafetyState.DAMPING:
                self._go(SafetyState.PASSIVE, reason, t)
                return
        if state in _ACTIVE:
            # 2. faults: invalid input, stale LowState, fall, stale MPC / policy
            if fault is not None:
                self._go(SafetyState.DAMPING, fault, t)
                return
            if self.lowstate is None:
                self._go(SafetyState.DAMPING, "no LowState", t)
                return
            age_s = t - self.lowstate.stamp
            if age_s > cfg.max_lowstate_age_s:
                self._go(SafetyState.DAMPING, f"LowState stale: age {age_s:.4f} s > {cfg.max_lowstate_age_s} s", t)
                return
            if self.lowstate.max_abs_dq > cfg.max_joint_velocity:
                self._go(SafetyState.DAMPING, f"joint velocity {self.lowstate.max_abs_dq:.1f} rad/s > "
                         f"{cfg.max_joint_velocity:g} rad/s", t)
                return
            fall = self._fall_problem()
            if fall is not None:
                self._go(SafetyState.DAMPING, fall, t)
                return
            if state is SafetyState.LOCOMOTION:
                problem = self._locomotion_inputs_problem()
                if problem is not None:
                    self._go(SafetyState.DAMPING, problem, t)
                    return
        # 3. progression
        wants = {kind: reason for kind, reason in requests}
        elapsed = t - self._state_since
        if state is SafetyState.PASSIVE:
            if self.lowstate is None or t - self.lowstate.stamp > cfg.max_lowstate_age_s:
                # Nothing (current) to stand up from: keep a stand-up request for later.
                self._requests.extend(r for r in requests if r[0] == "stand_up")
                return
            if "stand_up" in wants:
                self._go(SafetyState.STAND_UP, wants["stand_up"], t)
            elif cfg.auto_stand_up and elapsed >= cfg.passive_duration_s:
                self._go(SafetyState.STAND_UP, "auto stand-up", t)
        elif state is SafetyState.STAND_UP:
            if t - self._stand_t0 >= cfg.stand_up_duration_s:
                self._go(SafetyState.HOLD, "stand-up finished", t)
        elif state is SafetyState.HOLD:
            if "stand_up" in wants:
                self._go(SafetyState.STAND_UP, wants["stand_up"], t)
                return
            requested = "locomotion" in wants
            if requested or (cfg.auto_locomotion and elapsed >= cfg.hold_duration_s):
                if self._locomotion_inputs_problem() is None:
                    self._go(SafetyState.LOCOMOTION, wants.get("locomotion", "auto locomotion: inputs fresh"), t)
                elif requested:
                    # Keep the request until the inputs are there.
                    self._requests.append(("locomotion", wants["locomotion"]))
        elif state is SafetyState.LOCOMOTION:
            if "stand_up" in wants:
                self._go(SafetyState.STAND_UP, wants["stand_up"], t)

    # ------------------------------------------------------------------ commands
    def _tick_stamp(self, t: float) -> tuple[int, float]:
        if self.lowstate is None:
            return 0, t
        return self.lowstate.tick, self.lowstate.stamp

    def _damping_command(self, t: float) -> MotorCommand:
        tick, stamp = self._tick_stamp(t)
        q = self.lowstate.q.copy() if self.lowstate is not None else DEFAULT_JOINT_POSITIONS.copy()
        return MotorCommand(
            tick=tick,
            stamp=stamp,
            q=q,
            dq=np.zeros(NUM_JOINTS),
            kp=np.zeros(NUM_JOINTS),
            kd=np.full(NUM_JOINTS, self.config.damping_kd),
            tau=np.zeros(NUM_JOINTS),
            mode=_SERVO.copy(),
        )

    def _stand_command(self, t: float, q: np.ndarray) -> MotorCommand:
        tick, stamp = self._tick_stamp(t)
        return MotorCommand(
            tick=tick,
            stamp=stamp,
            q=q,
            dq=np.zeros(NUM_JOINTS),
            kp=np.full(NUM_JOINTS, self.config.stand_kp),
            kd=np.full(NUM_JOINTS, self.config.stand_kd),
            tau=np.zeros(NUM_JOINTS),
            mode=_SERVO.copy(),
        )

    def stand_up_target(self, t: float) -> np.ndarray:
        """Interpolated stand-up joint target at time t (smoothstep from q0 to the default pose)."""
        s = smoothstep((t - self._stand_t0) / self.config.stand_up_duration_s)
        return self._stand_q0 + s * (DEFAULT_JOINT_POSITIONS - self._stand_q0)

    def _command(self, t: float) -> MotorCommand:
        state = self.state
        if state is SafetyState.LOCOMOTION:
            tick, stamp = self._tick_stamp(t)
            pol = self.policy
            tau_ff, q_ref, dq_ref = self.mpc_now() if self.mpc is not None else (None, None, None)
            action = None if pol is None else pol.action
            if q_ref is not None and self.policy_fallback():
                action = q_ref  # the policy is late: hold the MPC's reference instead
                self.policy_fallback_ticks += 1
            return self.llc.compute(action, tau_ff, q_ref, tick=tick, stamp=stamp, dq_ref=dq_ref)
        if state is SafetyState.STAND_UP:
            return self._stand_command(t, self.stand_up_target(t))
        if state is SafetyState.HOLD:
            return self._stand_command(t, DEFAULT_JOINT_POSITIONS.copy())
        return self._damping_command(t)
