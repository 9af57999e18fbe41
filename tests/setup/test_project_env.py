"""The one-command set-up: a second run does no work; a changed .msg is rebuilt.

Runs the real ``scripts/project_env.py`` on a scratch copy of the repository
(scripts, requirements, go2_msgs) that reuses this checkout's virtual
environment, so the test builds go2_msgs with colcon for real without touching
the main workspace.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]


def _setup(repo: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items()
           if k not in ("GO2_ENV_READY", "AMENT_PREFIX_PATH", "CMAKE_PREFIX_PATH", "PYTHONPATH",
                        "COLCON_PREFIX_PATH", "LD_LIBRARY_PATH", "VIRTUAL_ENV")}
    return subprocess.run([sys.executable, str(repo / "scripts" / "bringup.py"), "--setup-only"],
                          env=env, capture_output=True, text=True, timeout=600, check=False)


def _import_field(repo: Path, field: str) -> str:
    code = ("import os,sys; sys.path.insert(0, os.path.join(sys.argv[1], 'scripts')); "
            "import project_env as p; env = p.runtime_env(); "
            "import subprocess; print(subprocess.run([str(p.venv_python()), '-c', "
            "'from go2_msgs.msg import PolicyAction; print(hasattr(PolicyAction(), \"' + sys.argv[2] + '\"))'], "
            "env=env, capture_output=True, text=True).stdout.strip())")
    out = subprocess.run([sys.executable, "-c", code, str(repo), field],
                         capture_output=True, text=True, check=True)
    return out.stdout.strip()


@pytest.fixture(scope="module")
def scratch_repo(tmp_path_factory) -> Path:
    venv = REPO_ROOT / ".venv"
    stamp = REPO_ROOT / ".setup_state" / "venv.json"
    if not venv.exists() or not stamp.exists() or os.environ.get("ROS_DISTRO") == "jazzy":
        pytest.skip("needs the wheel-based .venv made by scripts/test.py")
    repo = tmp_path_factory.mktemp("repo")
    shutil.copytree(REPO_ROOT / "scripts", repo / "scripts",
                    ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copytree(REPO_ROOT / "requirements", repo / "requirements")
    shutil.copytree(REPO_ROOT / "src" / "go2_msgs", repo / "src" / "go2_msgs")
    (repo / ".venv").symlink_to(venv)
    (repo / ".setup_state").mkdir()
    shutil.copy(stamp, repo / ".setup_state" / "venv.json")
    return repo


def test_first_run_builds_second_run_does_nothing(scratch_repo):
    first = _setup(scratch_repo)
    assert first.returncode == 0, first.stdout + first.stderr
    assert "building ros2_ws: go2_msgs" in first.stdout
    assert (scratch_repo / "ros2_ws" / "install" / "go2_msgs").is_dir()

    second = _setup(scratch_repo)
    assert second.returncode == 0, second.stdout + second.stderr
    assert "installing" not in second.stdout and "building" not in second.stdout, second.stdout


def test_changed_msg_is_rebuilt(scratch_repo):
    assert _setup(scratch_repo).returncode == 0
    assert _import_field(scratch_repo, "extra_test_field") == "False"
    msg = scratch_repo / "src" / "go2_msgs" / "msg" / "PolicyAction.msg"
    msg.write_text(msg.read_text() + "float64 extra_test_field  # added by the test\n")
    run = _setup(scratch_repo)
    assert run.returncode == 0, run.stdout + run.stderr
    assert "building ros2_ws: go2_msgs" in run.stdout
    assert _import_field(scratch_repo, "extra_test_field") == "True"


def test_broken_msg_fails_with_a_clear_message(scratch_repo):
    msg = scratch_repo / "src" / "go2_msgs" / "msg" / "Broken.msg"
    msg.write_text("not_a_type value\n")
    try:
        run = _setup(scratch_repo)
    finally:
        msg.unlink()
    assert run.returncode == 2
    assert "colcon build failed" in run.stderr
    assert "what to do" in run.stderr
