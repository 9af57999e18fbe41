"""Heading hold: the yaw-rate command that keeps (or turns) the heading as commanded.

A velocity command ``(vx, vy, wz)`` asks for a yaw *rate*; tracking a rate alone
lets the heading drift (a robot told ``wz = 0`` walked 58 deg off its start line in
17.5 s).  As legged_gym's heading command does, the heading target is integrated
from the commanded rate, and the yaw rate passed on to the controllers is::

    wz_eff = clip(wz + gain * wrap(yaw_target - yaw), wz_limits)
    yaw_target(t) = yaw(t_0) + integral_{t_0}^{t} wz dt

from ``t_0``, the first tick of locomotion (before it, ``wz_eff = wz`` and the
target follows the measured yaw, so standing up never winds the target up).  The
MPC node runs it, from the tick's inputs (the sim time, the command, the estimated yaw
and the start of LOCOMOTION that the estimate carries), and sends the result with its
output (``MpcOutput.command``): the policy observes that command, so the MPC's reference
and the policy's command observation agree by construction.

Units: rad, rad/s, s.  Yaw is the Z-Y-X yaw of the base in the world (odom) frame.

Before the heading hold, the command is slew-rate limited (``CommandRamp``): from zero
at the start of locomotion, it moves to the command at ``linear_accel`` / ``yaw_accel``.
The heading target integrates the ramped rate.
"""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np

#: The LLC state of ``/controller/status`` in which the gait runs.
LOCOMOTION_STATE = "LOCOMOTION"
_STATUS_TIME = re.compile(r"\(t=([-+0-9.eE]+) s\)\s*$")


def parse_controller_status(text: str) -> tuple[str, float | None]:
    """(state, sim time or None) of a ``/controller/status`` text ``"STATE: reason (t=12.345 s)"``
    (the estimator node stamps each transition with the sim time of its tick)."""
    state = text.partition(":")[0].strip()
    return state, _status_time(text)


#: The end of the reason of a transition the operator asked for (the LLC's services), e.g.
#: ``"DAMPING: damp requested (service) (t=12.000 s)"``: a deliberate stop, not a fault.
OPERATOR_REQUEST = "(service)"


def operator_requested(reason: str) -> bool:
    """Whether a transition's reason (``status_reason``) says the operator asked for it."""
    return reason.rstrip().endswith(OPERATOR_REQUEST)


def status_reason(text: str) -> str:
    """The reason of a ``/controller/status`` text, without its ``(t=.. s)`` stamp."""
    return _STATUS_TIME.sub("", text.partition(":")[2]).strip()


def _status_time(text: str) -> float | None:
    match = _STATUS_TIME.search(text)
    if match:
        try:
            t = float(match.group(1))
        except ValueError:
            t = math.nan
        if math.isfinite(t):
            return t
    return None


class LocomotionClock:
    """Whether a tick at sim time ``t`` is in LOCOMOTION, from the start of LOCOMOTION the
    tick's estimate carries (``EstimatedState.locomotion_since``)."""

    def __init__(self) -> None:
        self.since: float | None = None

    def set(self, since: float) -> bool:
        """The estimate's start of LOCOMOTION, s (NaN: not in LOCOMOTION); whether it changed."""
        new = None if math.isnan(since) else float(since)
        changed = new != self.since
        self.since = new
        return changed

    def __call__(self, t: float) -> bool:
        return self.since is not None and t >= self.since - 1e-9


@dataclasses.dataclass
class HeadingConfig:
    """Heading hold settings (``heading.*`` parameters of the MPC and policy nodes)."""

    #: Hold the heading (False: pass the commanded yaw rate through unchanged).
    enabled: bool = True
    #: Yaw-rate correction per rad of heading error, 1/s (legged_gym's heading command: 0.5).
    gain: float = 0.5
    #: Largest correction added to the commanded rate, rad/s.
    max_correction: float = 0.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain) and self.gain >= 0.0):
            raise ValueError("heading.gain must be finite and >= 0")
        if not (math.isfinite(self.max_correction) and self.max_correction >= 0.0):
            raise ValueError("heading.max_correction must be finite and >= 0")


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi), rad."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def yaw_of_quaternion(w: float, x: float, y: float, z: float) -> float:
    """Z-Y-X yaw of a w-x-y-z unit quaternion, rad."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class HeadingHold:
    """Integrates the heading target and corrects the commanded yaw rate (see the module
    docstring).  ``update`` is called once per control tick, in time order."""

    def __init__(self, config: HeadingConfig | None = None) -> None:
        self.config = config or HeadingConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the target (a restart, or locomotion stopped)."""
        self.target: float | None = None
        self._last_t: float | None = None

    @property
    def active(self) -> bool:
        return self.target is not None

    def update(self, t: float, yaw: float, command, locomotion: bool) -> np.ndarray:
        """The command with the heading-holding yaw rate, (3,) ``(vx, vy, wz_eff)``.

        Args:
            t: sim time of the state, s.
            yaw: measured base yaw, rad.
            command: (3,) commanded ``(vx, vy, wz)``, body frame, m/s and rad/s.
            locomotion: whether the LLC is in LOCOMOTION (else the target is released).
        """
        out = np.array(command, dtype=float)
        if not self.config.enabled or not locomotion:
            self.reset()
            return out
        if self.target is None:
            self.target, self._last_t = yaw, t
        else:
            self.target = wrap_angle(self.target + out[2] * max(t - self._last_t, 0.0))
            self._last_t = t
        limit = self.config.max_correction
        correction = self.config.gain * wrap_angle(self.target - yaw)
        out[2] += min(max(correction, -limit), limit)
        return out


@dataclasses.dataclass
class CommandRampConfig:
    """Slew-rate limit of the velocity command (``command_ramp.*`` parameters of the MPC
    node).  A start from standing is then a ramp, not a step: with the step, the MPC
    asked for ~9 m/s^2 at the first tick of locomotion, its two stance feet at the
    friction cone (docs/robot.md, Unitree's simulator).  The ramp starts at the
    estimate's ``locomotion_since``, so lockstep runs stay deterministic."""

    #: Ramp the command (False: pass it through unchanged).
    enabled: bool = True
    #: Largest rate of change of the commanded vx and vy, m/s^2 (0.5 m/s takes 0.5 s).
    linear_accel: float = 1.0
    #: Largest rate of change of the commanded yaw rate, rad/s^2.
    yaw_accel: float = 2.0

    def __post_init__(self) -> None:
        for name in ("linear_accel", "yaw_accel"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"command_ramp.{name} must be finite and > 0, got {value!r}")


class CommandRamp:
    """The command the controllers follow: from zero at the first tick of locomotion, it
    moves towards the commanded ``(vx, vy, wz)`` at most ``linear_accel`` / ``yaw_accel``
    per second (outside locomotion it is zero, so every start ramps).  ``update`` is
    called once per control tick, in time order; body frame, m/s and rad/s."""

    def __init__(self, config: CommandRampConfig | None = None) -> None:
        self.config = config or CommandRampConfig()
        self.reset()

    def reset(self) -> None:
        """Back to standing (a restart, or locomotion stopped)."""
        self.value = np.zeros(3)
        self._last_t: float | None = None

    def update(self, t: float, command, locomotion: bool) -> np.ndarray:
        """(3,) the ramped command at sim time ``t`` s for the commanded ``command`` (3,)."""
        command = np.array(command, dtype=float)
        if not self.config.enabled:
            return command
        if not locomotion:
            # Standing: plan for standing still, so that the outputs the LLC takes over at
            # the first ticks of locomotion (computed just before it) ask for no start either.
            self.reset()
            return self.value.copy()
        dt = 0.0 if self._last_t is None else max(t - self._last_t, 0.0)
        self._last_t = t
        step = np.array([self.config.linear_accel, self.config.linear_accel, self.config.yaw_accel]) * dt
        self.value = self.value + np.clip(command - self.value, -step, step)
        return self.value.copy()


class ControllerCommand:
    """The command a controller follows at a tick: the command ramped from standing
    (``CommandRamp``), then with the heading-holding yaw rate (``HeadingHold``). The MPC
    node (``command_input.CommandInput``) and the offline loop each run one; the policy
    observes the result (``MpcOutput.command``)."""

    def __init__(self, heading: HeadingConfig | None = None, ramp: CommandRampConfig | None = None) -> None:
        self.ramp = CommandRamp(ramp)
        self.heading = HeadingHold(heading)

    def reset(self) -> None:
        """Forget the ramp and the heading target (a restart)."""
        self.ramp.reset()
        self.heading.reset()

    def update(self, t: float, yaw: float, command, locomotion: bool) -> np.ndarray:
        """(3,) ``(vx, vy, wz_eff)`` for the state at sim time ``t`` s with base yaw ``yaw``
        rad, the commanded ``command`` (3,) and whether the LLC is in LOCOMOTION."""
        return self.heading.update(t, yaw, self.ramp.update(t, command, locomotion), locomotion)
