"""Parameters of the CCMPC node itself (the controller's are ``config.CcmpcConfig``)."""

from __future__ import annotations

import dataclasses
from typing import Literal

from go2_common.heading import CommandRampConfig, HeadingConfig


@dataclasses.dataclass
class CcmpcNodeConfig:
    #: ``lockstep``: solve every tick in order; ``realtime``: skip a backlog to the newest tick.
    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: Initial velocity command (vx m/s, vy m/s, wz rad/s, body frame) until /cmd_vel arrives.
    cmd_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Publish /ccmpc/markers (the plan for RViz / Foxglove, ``ccmpc_node.markers``) every this
    #: many solved ticks: 17 = ~29 Hz, a display rate; 0: never.
    markers_every_ticks: int = 17
    #: Heading hold of the commanded yaw rate (go2_common.heading).
    heading: HeadingConfig = dataclasses.field(default_factory=HeadingConfig)
    #: Slew-rate limit of the command (go2_common.heading; the policy observes the result).
    command_ramp: CommandRampConfig = dataclasses.field(default_factory=CommandRampConfig)

    def __post_init__(self) -> None:
        if self.markers_every_ticks < 0:
            raise ValueError(f"markers_every_ticks must be >= 0, got {self.markers_every_ticks!r}")
