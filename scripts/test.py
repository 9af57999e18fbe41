#!/usr/bin/env python3
"""Run the whole test suite: ``python3 scripts/test.py [pytest args...]``.

On first use this sets up the environment (venv, pinned dependencies, colcon
workspace; see scripts/project_env.py), then runs pytest inside it.  Extra
arguments go to pytest, e.g. ``python3 scripts/test.py tests/unit -k kalman``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    import pytest  # available inside the environment only

    os.chdir(project_env.REPO_ROOT)
    # Each test run gets its own DDS domain so that a running bringup (domain 0)
    # and the tests do not see each other's topics.
    os.environ.setdefault("ROS_DOMAIN_ID", str(100 + os.getpid() % 100))
    code = pytest.main(sys.argv[1:])
    if code == pytest.ExitCode.NO_TESTS_COLLECTED:
        print("[test] no tests were collected: treating as a failure", file=sys.stderr)
        return 1
    return int(code)


if __name__ == "__main__":
    sys.exit(main())
