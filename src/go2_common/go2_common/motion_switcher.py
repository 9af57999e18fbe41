"""Releasing the Go2's sport mode before low-level control, as unitree_sdk2's
``MotionSwitcherClient`` does: the robot runs Unitree's own locomotion controller until it is
released, and would fight any rt/lowcmd.

The service is an RPC over two DDS topics, ``rt/api/motion_switcher/request``
(unitree_api Request) and ``rt/api/motion_switcher/response`` (Response), matched by the
request's ``header.identity.id``.  ``CheckMode`` (API 1001) answers the active mode as JSON
(``{"name": "normal", ...}``; an empty name: released); ``ReleaseMode`` (1003) releases it.
Unitree's simulator has no such service: ``SportModeRelease.release`` then says so.
"""

from __future__ import annotations

import json
import time
from typing import Callable

#: unitree_sdk2 motion_switcher API ids.
CHECK_MODE = 1001
SELECT_MODE = 1002
RELEASE_MODE = 1003
REQUEST_TOPIC = "/api/motion_switcher/request"
#: A call's request is sent again this often until its answer comes, s.
RESEND_S = 0.2
RESPONSE_TOPIC = "/api/motion_switcher/response"


class MotionSwitcherError(RuntimeError):
    """The sport mode could not be released (the robot answered, but kept it)."""


class SportModeRelease:
    """The client on an rclpy ``node``; ``spin(timeout_s)`` serves the node's callbacks."""

    def __init__(self, node, spin: Callable[[float], None], timeout_s: float = 1.0) -> None:
        from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: PLC0415
        from unitree_api.msg import Request, Response  # noqa: PLC0415

        self._node, self._spin, self._timeout_s = node, spin, timeout_s
        self._Request = Request
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        self._publisher = node.create_publisher(Request, REQUEST_TOPIC, qos)
        self._answers: dict[int, object] = {}
        self._subscription = node.create_subscription(
            Response, RESPONSE_TOPIC, lambda m: self._answers.__setitem__(m.header.identity.id, m), qos)

    def close(self) -> None:
        self._node.destroy_publisher(self._publisher)
        self._node.destroy_subscription(self._subscription)

    def service_present(self, wait_s: float) -> bool:
        """Whether a motion_switcher server reads the request topic (within ``wait_s``)."""
        deadline = time.monotonic() + wait_s
        while self._publisher.get_subscription_count() == 0:
            if time.monotonic() > deadline:
                return False
            self._spin(0.05)
        return True

    def call(self, api_id: int, parameter: dict | None = None) -> tuple[int, str]:
        """(status code, data) of one call; (-1, "") when no answer came in time."""
        request = self._Request()
        request.header.identity.id = time.monotonic_ns()
        request.header.identity.api_id = api_id
        request.parameter = json.dumps(parameter or {})
        # Sent again every RESEND_S until answered (same id): a request written before the
        # server's reader has matched this writer -- discovery is not symmetric -- is lost.
        deadline = time.monotonic() + self._timeout_s
        sent = 0.0
        while request.header.identity.id not in self._answers:
            now = time.monotonic()
            if now > deadline:
                return -1, ""
            if now - sent >= RESEND_S:
                self._publisher.publish(request)
                sent = now
            self._spin(0.02)
        answer = self._answers.pop(request.header.identity.id)
        return int(answer.header.status.code), answer.data

    def active_mode(self) -> str | None:
        """The active motion mode's name ("" when released), or None without an answer."""
        code, data = self.call(CHECK_MODE)
        if code != 0:
            return None
        try:
            return str(json.loads(data or "{}").get("name", ""))
        except ValueError:
            return None

    def release(self, discover_s: float = 2.0, release_timeout_s: float = 10.0) -> str:
        """Release the sport mode; what happened, as a sentence.  Raises
        MotionSwitcherError when the robot answers but keeps its mode."""
        if not self.service_present(discover_s):
            return ("no motion_switcher service (a simulator, or a robot without one): "
                    "nothing to release")
        mode = self.active_mode()
        if mode is None:
            raise MotionSwitcherError("the motion_switcher service did not answer CheckMode")
        if mode == "":
            return "sport mode already released"
        deadline = time.monotonic() + release_timeout_s
        while mode:
            if time.monotonic() > deadline:
                raise MotionSwitcherError(f"sport mode {mode!r} still active after {release_timeout_s:g} s: "
                                          "release it from the Unitree app and try again")
            self.call(RELEASE_MODE)
            self._spin(0.5)
            mode = self.active_mode()
            if mode is None:
                raise MotionSwitcherError("the motion_switcher service stopped answering")
        return "released the sport mode"
