"""Shared pytest configuration: make the in-repo packages importable without colcon.

Unit tests import the ROS-free cores straight from ``src/<package>``; node tests
need the environment of ``scripts/test.py`` (venv + sourced ros2_ws).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys
from pathlib import Path


def _osmesa_loads() -> bool:
    """Whether libOSMesa can be loaded here (found *and* dlopen-able)."""
    name = ctypes.util.find_library("OSMesa")
    if name is None:
        return False
    try:
        ctypes.CDLL(name)
    except OSError:
        return False
    return True


#: Offscreen rendering for the render test only.  MUJOCO_GL=osmesa makes every
#: ``import mujoco`` fail where libOSMesa is missing, so it is set only where the
#: library loads; elsewhere the render test skips (tests/unit/sim_bridge_node/test_video.py).
OSMESA_AVAILABLE = _osmesa_loads()
if OSMESA_AVAILABLE:
    os.environ.setdefault("MUJOCO_GL", "osmesa")

REPO_ROOT = Path(__file__).resolve().parent.parent
# tests/ itself, for the shared helpers (harness.py).
sys.path.insert(0, str(Path(__file__).resolve().parent))
for package_dir in sorted((REPO_ROOT / "src").iterdir()):
    if (package_dir / "setup.py").exists() and str(package_dir) not in sys.path:
        sys.path.insert(0, str(package_dir))
