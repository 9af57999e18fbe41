"""Every package.xml declares what its Python code imports (ROS packages and the system
Python packages rosdep knows), so that a native ROS workspace gets them installed."""

from __future__ import annotations

import ast
import re
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
#: Imported top-level module -> the dependency key a package.xml names for it.
PYTHON_KEYS = {"numpy": "python3-numpy", "yaml": "python3-yaml", "matplotlib": "python3-matplotlib"}
#: Imported modules that are ROS packages of their own name.
ROS_PACKAGES = {"rclpy", "std_msgs", "geometry_msgs", "nav_msgs", "sensor_msgs", "tf2_msgs",
                "diagnostic_msgs", "rcl_interfaces", "rosgraph_msgs", "builtin_interfaces", "ament_index_python",
                "visualization_msgs", "std_srvs", "unitree_go", "unitree_api"}
#: The pip-only dependencies (requirements/*.lock; no rosdep key is needed for them).
PIP_ONLY = {"mujoco", "pinocchio", "osqp", "scipy", "filterpy", "torch", "rsl_rl", "tensordict",
            "numba", "rosbags", "ruamel", "mcap", "tqdm", "imageio", "imageio_ffmpeg", "tensorboard", "pytest",
            "foxglove", "evdev", "cyclonedds", "crcmod", "pybullet", "ray"}


def _python_packages() -> list[Path]:
    return sorted(p.parent for p in SRC.glob("*/package.xml") if (p.parent / "setup.py").exists())


def _declared(package_dir: Path) -> set[str]:
    text = (package_dir / "package.xml").read_text()
    return set(re.findall(r"<(?:exec_depend|depend)>\s*([^<\s]+)\s*</", text))


def _imports(package_dir: Path) -> set[str]:
    """Top-level modules imported anywhere in the package's Python sources."""
    found = set()
    for path in (package_dir / package_dir.name).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                found.add(node.module.split(".")[0])
    return found


@pytest.mark.parametrize("package_dir", _python_packages(), ids=lambda p: p.name)
def test_imports_are_declared(package_dir):
    own = {p.name for p in SRC.iterdir() if (p / "package.xml").exists()}
    imports = _imports(package_dir) - {package_dir.name} - set(sys.stdlib_module_names) - PIP_ONLY
    needed = {PYTHON_KEYS.get(m, m) for m in imports if m in PYTHON_KEYS or m in ROS_PACKAGES or m in own}
    unknown = imports - set(PYTHON_KEYS) - ROS_PACKAGES - own
    assert not unknown, f"{package_dir.name} imports {sorted(unknown)}: add them to PIP_ONLY or the maps above"
    missing = needed - _declared(package_dir)
    assert not missing, f"{package_dir.name}/package.xml does not declare {sorted(missing)}"
