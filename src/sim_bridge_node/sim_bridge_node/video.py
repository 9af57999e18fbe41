"""Offscreen mp4 of a simulation with a camera that follows the base.

Needs an OpenGL backend without a screen: set ``MUJOCO_GL=osmesa`` (Debian:
libosmesa6) or ``egl`` before Python imports mujoco.  Frames are taken at
``fps`` in sim time, so the video plays at real speed whatever the real-time
factor of the run was.
"""

from __future__ import annotations

import mujoco

from go2_common import constants as C


class FollowCameraVideo:
    """Capture frames of ``sim`` (a Go2Simulator) into ``path`` (mp4, H.264 via imageio-ffmpeg)."""

    def __init__(self, sim, path: str, fps: float = 30.0, width: int = 640, height: int = 480) -> None:
        import imageio.v2 as imageio  # noqa: PLC0415 (only needed when rendering)

        self._sim = sim
        self._renderer = mujoco.Renderer(sim.model, height=height, width=width)
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self._camera.trackbodyid = sim.indices.base_body_id
        self._camera.distance = 1.6
        self._camera.azimuth = 135.0
        self._camera.elevation = -20.0
        self._ticks_per_frame = max(1, int(round(1.0 / (fps * C.CONTROL_DT))))
        self._writer = imageio.get_writer(path, fps=1.0 / (self._ticks_per_frame * C.CONTROL_DT),
                                          codec="libx264", quality=7, macro_block_size=8)
        self.frames = 0

    def maybe_capture(self) -> None:
        if self._sim.tick % self._ticks_per_frame:
            return
        self._renderer.update_scene(self._sim.data, camera=self._camera)
        self._writer.append_data(self._renderer.render())
        self.frames += 1

    def close(self) -> None:
        self._writer.close()
        self._renderer.close()
