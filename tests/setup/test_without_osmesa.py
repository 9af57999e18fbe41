"""The README's test command on a machine without libOSMesa: every test module
still imports, and only the render test skips, saying why.

libOSMesa is hidden from a child pytest in a private mount namespace
(``unshare --mount``): each of its files is over-mounted with an empty file, so
``dlopen`` fails exactly as on a machine that never installed it.  Where the
library is absent already, the child simply runs without it.
"""

from __future__ import annotations

import glob
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[2]
LIBRARY_GLOBS = ("/usr/lib/*/libOSMesa.so*", "/usr/lib/libOSMesa.so*", "/usr/local/lib/libOSMesa.so*")


def _hide_osmesa_and_run(pytest_args: list[str], tmp_path: Path) -> subprocess.CompletedProcess:
    libraries = sorted({os.path.realpath(p) for g in LIBRARY_GLOBS for p in glob.glob(g)})
    empty = tmp_path / "empty"
    empty.write_bytes(b"")
    mounts = "".join(f"mount --bind {empty} {lib} && " for lib in libraries)
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    child = f"{mounts}exec {sys.executable} -m pytest -p no:cacheprovider " + " ".join(pytest_args)
    return subprocess.run(["unshare", "--mount", "--propagation", "private", "sh", "-c", child],
                          cwd=REPO_ROOT, env=env, capture_output=True, text=True, timeout=600,
                          check=False)


@pytest.fixture(scope="module")
def can_unshare() -> None:
    if shutil.which("unshare") is None:
        pytest.skip("needs util-linux's unshare")
    probe = subprocess.run(["unshare", "--mount", "true"], capture_output=True, check=False)
    if probe.returncode != 0:
        pytest.skip(f"cannot make a mount namespace here: {probe.stderr.decode().strip()}")


def test_every_test_module_imports_without_osmesa(can_unshare, tmp_path):
    result = _hide_osmesa_and_run(["--collect-only", "-q", "tests/unit", "tests/nodes",
                                   "tests/closed_loop"], tmp_path)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "error" not in result.stdout.splitlines()[-1].lower(), result.stdout[-2000:]


def test_the_render_test_skips_and_says_why(can_unshare, tmp_path):
    result = _hide_osmesa_and_run(["-q", "-rs", "tests/unit/sim_bridge_node/test_video.py"], tmp_path)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "1 skipped" in result.stdout
    assert "apt-get install libosmesa6" in result.stdout
