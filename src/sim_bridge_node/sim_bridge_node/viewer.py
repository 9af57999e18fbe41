"""MuJoCo's passive viewer on the running simulation (``bringup.py --viewer``).

A window (GLFW; it needs a display: ``DISPLAY``, e.g. Xvfb's) that shows the simulation
as it runs, with MuJoCo's own mouse controls; the camera follows the base. The bridge
hands it the state at most ``fps`` times per wall second (``sync`` copies the state and
renders in the viewer's thread), so the 500 Hz loop pays only for those copies. Closing
the window ends the view, not the simulation.
"""

from __future__ import annotations

import threading
import time

import mujoco

#: Wall time ``close`` waits for the viewer's thread to tear its window down, s.
CLOSE_TIMEOUT_S = 5.0


class ViewerError(RuntimeError):
    """The viewer could not open (no display, no GLFW)."""


class LiveViewer:
    """``mujoco.viewer.launch_passive`` on ``sim`` (a Go2Simulator), synced at ``fps`` (wall clock)."""

    def __init__(self, sim, fps: float = 30.0) -> None:
        import mujoco.viewer  # noqa: PLC0415 (GLFW: only with --viewer)

        self._period = 1.0 / fps
        self._next = 0.0
        before = set(threading.enumerate())
        try:
            self._handle = mujoco.viewer.launch_passive(sim.model, sim.data, show_left_ui=False,
                                                        show_right_ui=False)
        except Exception as exc:  # noqa: BLE001 - GLFW reports a missing display in many ways
            raise ViewerError(f"MuJoCo's viewer could not open ({exc}); it needs a display "
                              "(DISPLAY; without one: xvfb-run -a)") from None
        # launch_passive renders in a daemon thread of its own and returns no handle to it.
        self._threads = [t for t in threading.enumerate() if t not in before]
        with self._handle.lock():
            camera = self._handle.cam
            camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
            camera.trackbodyid = sim.indices.base_body_id
            camera.distance, camera.azimuth, camera.elevation = 1.6, 135.0, -20.0
        self.frames = 0
        self.closed_by_user = False

    def maybe_sync(self) -> None:
        """Show the current state if a frame is due (wall clock)."""
        now = time.monotonic()
        if now < self._next or self.closed_by_user:
            return
        self._next = now + self._period
        if not self._handle.is_running():
            self.closed_by_user = True  # the simulation goes on without it
            return
        self._handle.sync()
        self.frames += 1

    def close(self) -> None:
        """Close the window and wait for the viewer's thread to end: a daemon thread still
        swapping buffers while the process exits makes Xlib abort it (GLXBadDrawable), so
        the bridge would exit 1 or hang after a clean run."""
        self._handle.close()
        deadline = time.monotonic() + CLOSE_TIMEOUT_S
        for thread in self._threads:
            thread.join(timeout=max(0.0, deadline - time.monotonic()))
