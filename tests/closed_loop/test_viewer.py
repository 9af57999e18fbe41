"""``bringup.py --viewer`` under Xvfb: MuJoCo's viewer window shows the walking robot
(two screenshots of the X display, taken while it walks, differ and are not blank)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def xvfb_display():
    server = shutil.which("Xvfb")
    if server is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb; .ci/run installs it)")
    number = 90 + os.getpid() % 100
    proc = subprocess.Popen([server, f":{number}", "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    socket = Path(f"/tmp/.X11-unix/X{number}")
    deadline = time.monotonic() + 20
    while not socket.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert socket.exists(), f"Xvfb :{number} did not start"
    yield f":{number}"
    proc.terminate()
    proc.wait(timeout=10)


def test_the_viewer_shows_the_walking_robot(xvfb_display, tmp_path):
    from PIL import ImageGrab

    env = {**os.environ, "DISPLAY": xvfb_display}
    env.pop("MUJOCO_GL", None)  # the window is GLFW's; the suite may have set osmesa
    bringup = subprocess.Popen([sys.executable, str(REPO_ROOT / "scripts" / "bringup.py"), "--controller",
                                "mpc_pd", "--duration", "6", "--viewer"],
                               stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(bringup.stdout), daemon=True)
    reader.start()
    shots = []
    try:
        deadline = time.monotonic() + 240
        while bringup.poll() is None and time.monotonic() < deadline and len(shots) < 2:
            if any("HOLD -> LOCOMOTION" in line for line in list(lines)):
                time.sleep(1.5)  # walking: the robot and its shadow move between the shots
                shots.append(np.asarray(ImageGrab.grab(xdisplay=xvfb_display).convert("RGB"), dtype=float))
            time.sleep(0.1)
        code = bringup.wait(timeout=240)
    finally:
        if bringup.poll() is None:
            bringup.kill()
    reader.join(timeout=10)
    output = "".join(lines)
    assert code == 0, output[-3000:]
    assert len(shots) == 2, output[-3000:]
    for i, shot in enumerate(shots):
        from PIL import Image

        Image.fromarray(shot.astype(np.uint8)).save(tmp_path / f"viewer_{i}.png")
    frames = [line for line in lines if "viewer:" in line and "frames" in line]
    assert frames and int(frames[-1].split("viewer:")[1].split()[0]) > 20, output[-2000:]
    # A rendered scene, not a blank window: many colours, and the two moments differ.
    assert shots[0].std() > 10.0 and len(np.unique(shots[0].reshape(-1, 3), axis=0)) > 200
    assert np.abs(shots[1] - shots[0]).mean() > 0.5, "the view did not change while the robot walked"
