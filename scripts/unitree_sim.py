#!/usr/bin/env python3
"""The simulated Go2 behind its own DDS interface (as Unitree's simulator):
``python3 scripts/unitree_sim.py [--domain-id 1] [--network-interface lo]``.

Sets up the environment on first use, as bringup.py does (scripts/project_env.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    from go2_bringup.unitree_sim import main as sim_main  # noqa: PLC0415

    return sim_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
