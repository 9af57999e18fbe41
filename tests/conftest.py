"""Shared pytest configuration: make the in-repo packages importable without colcon.

Unit tests import the ROS-free cores straight from ``src/<package>``; node tests
need the environment of ``scripts/test.py`` (venv + sourced ros2_ws).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

# Offscreen rendering in tests (mujoco reads this when it is first imported).
os.environ.setdefault("MUJOCO_GL", "osmesa")

REPO_ROOT = Path(__file__).resolve().parent.parent
# tests/ itself, for the shared helpers (harness.py).
sys.path.insert(0, str(Path(__file__).resolve().parent))
for package_dir in sorted((REPO_ROOT / "src").iterdir()):
    if (package_dir / "setup.py").exists() and str(package_dir) not in sys.path:
        sys.path.insert(0, str(package_dir))
