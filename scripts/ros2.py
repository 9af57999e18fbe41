#!/usr/bin/env python3
"""The project's ``ros2`` command outside the environment: ``python3 scripts/ros2.py ...``.

Sets up the environment when due (see scripts/project_env.py), re-executes itself
inside it and runs ``go2_tools.ros2cli`` (the ros2cli subset; ``bin/ros2`` is the
usual entry point and calls this script when the environment is not active).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    from go2_tools.ros2cli.main import main as ros2_main

    return ros2_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
