#!/usr/bin/env python3
"""Keyboard (or gamepad) teleop of the Go2: ``python3 scripts/teleop.py [--gamepad]``.

Publishes /cmd_vel with acceleration limits and calls the LLC's operator services (stand
up, walk, damp, reset, e-stop); see go2_tools/teleop.py for the keys.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    from go2_tools.teleop import main as teleop_main  # noqa: PLC0415

    return teleop_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
