"""Releasing the Go2's sport mode (go2_common.motion_switcher) against a motion_switcher
server played by CycloneDDS -- the robot's DDS -- on rt/api/motion_switcher/request and
/response, with unitree_sdk2's type names: a robot in sport mode is released, a simulator
without the service is reported as such, a robot that keeps its mode is an error."""

from __future__ import annotations

import json
import os
import threading
import time

import pytest

rclpy = pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")
pytest.importorskip("cyclonedds")

from unitree_api.msg import Request, Response  # noqa: E402

from go2_common.motion_switcher import CHECK_MODE, RELEASE_MODE, MotionSwitcherError, SportModeRelease  # noqa: E402
from unitree_reference import CYCLONE_ON_LOOPBACK, cyclone_from_ros, cyclone_type, ros_from_cyclone  # noqa: E402

pytestmark = pytest.mark.dds



class RobotMotionSwitcher(threading.Thread):
    """The robot's motion_switcher: CheckMode answers the mode, ReleaseMode releases it
    (unless ``keeps_mode``)."""

    def __init__(self, domain: int, keeps_mode: bool = False) -> None:
        super().__init__(daemon=True)
        from cyclonedds.domain import DomainParticipant  # noqa: PLC0415
        from cyclonedds.pub import DataWriter  # noqa: PLC0415
        from cyclonedds.sub import DataReader  # noqa: PLC0415
        from cyclonedds.topic import Topic  # noqa: PLC0415

        self.participant = DomainParticipant(domain)
        self.reader = DataReader(self.participant, Topic(self.participant, "rt/api/motion_switcher/request",
                                                         cyclone_type("Request", "unitree_api")))
        self.writer = DataWriter(self.participant, Topic(self.participant, "rt/api/motion_switcher/response",
                                                         cyclone_type("Response", "unitree_api")))
        self.mode, self.keeps_mode = "normal", keeps_mode
        self.calls: list[int] = []
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set():
            for sample in self.reader.take(N=10):
                request = ros_from_cyclone(sample, Request)
                api = request.header.identity.api_id
                self.calls.append(api)
                if api == RELEASE_MODE and not self.keeps_mode:
                    self.mode = ""
                answer = Response()
                answer.header.identity = request.header.identity
                answer.data = json.dumps({"name": self.mode, "form": "0"}) if api == CHECK_MODE else ""
                self.writer.write(cyclone_from_ros(answer))
            time.sleep(0.005)


@pytest.fixture
def client(monkeypatch):
    monkeypatch.setenv("CYCLONEDDS_URI", CYCLONE_ON_LOOPBACK)
    # Cyclone finds Fast DDS by multicast: discovery beyond localhost, as in robot mode.
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    rclpy.init()
    node = rclpy.create_node("motion_switcher_client")
    switcher = SportModeRelease(node, lambda t: rclpy.spin_once(node, timeout_sec=t), timeout_s=2.0)
    try:
        yield switcher
    finally:
        switcher.close()
        node.destroy_node()
        rclpy.shutdown()


def _domain() -> int:
    return int(os.environ.get("ROS_DOMAIN_ID", "0"))


def test_sport_mode_is_released(client):
    robot = RobotMotionSwitcher(_domain())
    robot.start()
    try:
        assert client.release(discover_s=20.0) == "released the sport mode"
    finally:
        robot.stop.set()
        robot.join(5.0)
    assert robot.mode == "" and robot.calls[0] == CHECK_MODE and RELEASE_MODE in robot.calls
    assert robot.calls[-1] == CHECK_MODE  # checked again after the release


def test_no_service_is_reported_and_not_an_error(client):
    assert "no motion_switcher service" in client.release(discover_s=1.0)


def test_a_robot_that_keeps_its_mode_is_an_error(client):
    robot = RobotMotionSwitcher(_domain(), keeps_mode=True)
    robot.start()
    try:
        with pytest.raises(MotionSwitcherError, match="still active"):
            client.release(discover_s=20.0, release_timeout_s=1.5)
    finally:
        robot.stop.set()
        robot.join(5.0)
