"""Parameters of the CCMPC node itself (the controller's are ``config.CcmpcConfig``)."""

from __future__ import annotations

import dataclasses
from typing import Literal


@dataclasses.dataclass
class CcmpcNodeConfig:
    #: ``lockstep``: solve every tick in order; ``realtime``: skip a backlog to the newest tick.
    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: Initial velocity command (vx m/s, vy m/s, wz rad/s, body frame) until /cmd_vel arrives.
    cmd_vel: tuple[float, float, float] = (0.0, 0.0, 0.0)
