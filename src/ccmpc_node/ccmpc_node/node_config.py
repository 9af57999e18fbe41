"""Parameters of the CCMPC node itself (the controller's are ``config.CcmpcConfig``)."""

from __future__ import annotations

import dataclasses
from typing import Literal

from go2_common.heading import HeadingConfig


@dataclasses.dataclass
class CcmpcNodeConfig:
    #: ``lockstep``: solve every tick in order; ``realtime``: skip a backlog to the newest tick.
    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: Initial velocity command (vx m/s, vy m/s, wz rad/s, body frame) until /cmd_vel arrives.
    cmd_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
    #: Heading hold of the commanded yaw rate (go2_common.heading).
    heading: HeadingConfig = dataclasses.field(default_factory=HeadingConfig)
