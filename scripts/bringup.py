#!/usr/bin/env python3
"""Start the Go2 decoupled locomotion stack: ``python3 scripts/bringup.py [options]``.

On first use this sets up the environment (venv, pinned dependencies, colcon
workspace; see scripts/project_env.py).  ``--setup-only`` does only that.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    setup_only = "--setup-only" in sys.argv[1:]
    project_env.ensure_environment(reexec=not setup_only)
    if setup_only:
        print("[setup] done: the environment is ready (python3 scripts/test.py runs the tests)")
        return 0
    try:
        from go2_bringup.cli import main as bringup_main  # noqa: PLC0415
    except KeyboardInterrupt:  # Ctrl-C while importing (before any node was started)
        return 130
    return bringup_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
