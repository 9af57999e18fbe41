"""The velocity command of the MPC node.

``CommandInput`` subscribes to ``/cmd_vel`` (non-finite commands are refused with a
warning, changes are logged) and gives the command to use at a tick:
``at(t, yaw, locomotion_since)`` = the command, ramped from standing and with the
heading-holding yaw rate (``go2_common.heading``).  The start of locomotion comes with
the tick's estimate (``EstimatedState.locomotion_since``), so that the command of a tick
depends on the ticks alone, not on when a status message was served.  The MPC sends the
command it used with its output (``MpcOutput.command``), which the policy observes:
one rule, applied once.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
from geometry_msgs.msg import Twist

from go2_common import conversions as cv
from go2_common.heading import CommandRampConfig, ControllerCommand, HeadingConfig, LocomotionClock
from go2_common.names import CMD_VEL
from go2_common.ros_support import COMMAND_QOS


class CommandInput:
    """/cmd_vel plus the heading hold, for ``node`` (an rclpy Node).

    Args:
        node: the node that owns the subscriptions and the logger.
        initial: (3,) command until /cmd_vel arrives: vx, vy (m/s), wz (rad/s), body frame.
        heading: heading-hold settings.
        ramp: slew-rate limit of the command (default ``CommandRampConfig()``).
        on_change: called after each accepted change of the command.
    """

    def __init__(self, node, initial, heading: HeadingConfig, ramp: CommandRampConfig | None = None,
                 on_change: Callable[[np.ndarray], None] | None = None) -> None:
        self.command = np.array(initial, dtype=float)
        self.rule = ControllerCommand(heading, ramp)
        self.locomotion = LocomotionClock()
        self._node = node
        self._on_change = on_change
        node.create_subscription(Twist, CMD_VEL, self._on_cmd_vel, COMMAND_QOS)

    def _note_locomotion(self, since: float) -> None:
        if self.locomotion.set(since) and self.locomotion.since is not None:
            ramp = self.rule.ramp.config
            how = (f"ramps to {self.command.tolist()} at {ramp.linear_accel:g} m/s^2, {ramp.yaw_accel:g} rad/s^2"
                   if ramp.enabled else f"is {self.command.tolist()} (no ramp)")
            self._node.get_logger().info(f"locomotion from t={self.locomotion.since:.3f} s: the command {how}")

    def _on_cmd_vel(self, msg: Twist) -> None:
        command = cv.twist_to_command(msg)
        if command is None:
            self._node.get_logger().warn(f"ignored /cmd_vel with NaN/inf: {msg}")
            return
        if not np.array_equal(command, self.command):
            self._node.get_logger().info(f"command {command.tolist()} (vx, vy, wz from /cmd_vel)")
        self.command = command
        if self._on_change is not None:
            self._on_change(command)

    def at(self, t: float, yaw: float, locomotion_since: float) -> np.ndarray:
        """(3,) the command for the state at sim time ``t`` s with base yaw ``yaw`` rad;
        ``locomotion_since``: the estimate's start of LOCOMOTION, s (NaN: not in it)."""
        self._note_locomotion(locomotion_since)
        return self.rule.update(t, yaw, self.command, self.locomotion(t))

    def reset(self) -> None:
        """Forget the heading target and the ramp (the simulation restarted)."""
        self.rule.reset()
