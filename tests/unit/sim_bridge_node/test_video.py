"""Offscreen mp4 of a simulation (sim_bridge_node.video) with the follow camera."""

from __future__ import annotations

import os

import imageio.v2 as imageio
import pytest

from go2_common import constants as C
from go2_common.types import MotorCommand
from sim_bridge_node.simulator import Go2Simulator, SimulatorConfig
from sim_bridge_node.video import FollowCameraVideo

pytestmark = pytest.mark.skipif(
    os.environ.get("MUJOCO_GL") not in ("osmesa", "egl"),
    reason="offscreen rendering needs libOSMesa (Debian/Ubuntu: apt-get install libosmesa6) "
           "or MUJOCO_GL=egl with libEGL; not found on this machine")


def test_video_has_one_frame_per_period_and_shows_the_robot(tmp_path):
    sim = Go2Simulator(SimulatorConfig())
    sim.reset(0, initial="standing")
    path = tmp_path / "run.mp4"
    video = FollowCameraVideo(sim, str(path), fps=25.0, width=160, height=120)
    sim.set_motor_command(MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=50.0, kd=1.5))
    for _ in range(250):  # 0.5 s of sim time at 25 frames/s -> 13 frames (ticks 0, 20, ..., 240)
        video.maybe_capture()
        sim.step_tick()
    video.close()
    assert video.frames == 13
    frames = [f for f in imageio.get_reader(str(path))]
    assert len(frames) == 13 and frames[0].shape[:2] == (120, 160)
    # The tracked robot is in the middle of the picture: the centre differs from the corners.
    centre = frames[-1][50:70, 70:90].astype(float).mean()
    corner = frames[-1][:15, :15].astype(float).mean()
    assert abs(centre - corner) > 10.0
