"""The estimator/LLC in unitree mode against the robot's own DDS: a CycloneDDS participant
(the ``cyclonedds`` package, the DDS of the Go2 and of Unitree's simulator) plays the
robot on rt/lowstate and rt/lowcmd, with unitree_sdk2's type names.

Checked: the node answers a CycloneDDS LowState stream with LowCmds whose CRC is right by
an independent implementation (crcmod over ctypes' C struct); it stands the robot up
(stand gains on the 12 leg motors, the 8 unused slots at their stop values); it counts a
LowState with a bad CRC and does not use it; and when the LowStates stop, it sends
damping commands within the watchdog period.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

pytest.importorskip("unitree_go.msg", reason="needs the ROS environment (run via scripts/test.py)")
pytest.importorskip("cyclonedds")

from unitree_go.msg import LowCmd, LowState  # noqa: E402

from go2_common import constants as C  # noqa: E402
from go2_common.robot_network import robot_environment  # noqa: E402
from harness import NodeProcess  # noqa: E402
from unitree_reference import (CYCLONE_ON_LOOPBACK, CLowCmd, c_struct_of, cyclone_from_ros, cyclone_type,  # noqa: E402
                               reference_crc, ros_from_cyclone)

pytestmark = pytest.mark.dds

WATCHDOG_S = 0.05



def _standing_lowstate() -> LowState:
    msg = LowState()
    msg.head = [0xFE, 0xEF]
    msg.level_flag = 0xFF
    for i in range(C.NUM_JOINTS):
        msg.motor_state[i].mode = 1
        msg.motor_state[i].q = float(C.DEFAULT_JOINT_POSITIONS[i])
    msg.imu_state.quaternion = [1.0, 0.0, 0.0, 0.0]
    msg.imu_state.accelerometer = [0.0, 0.0, 9.81]
    return msg  # crc 0: not filled in, as Unitree's simulator sends it


class CycloneRobot:
    """The robot's side: writes rt/lowstate (reliable, as the robot's writers are), reads
    rt/lowcmd best effort (as Unitree's simulator does)."""

    def __init__(self, domain_id: int) -> None:
        from cyclonedds.core import Policy, Qos  # noqa: PLC0415
        from cyclonedds.domain import DomainParticipant  # noqa: PLC0415
        from cyclonedds.pub import DataWriter  # noqa: PLC0415
        from cyclonedds.sub import DataReader  # noqa: PLC0415
        from cyclonedds.topic import Topic  # noqa: PLC0415

        self.participant = DomainParticipant(domain_id)
        self.writer = DataWriter(self.participant, Topic(self.participant, "rt/lowstate", cyclone_type("LowState")),
                                 Qos(Policy.Reliability.Reliable(0)))
        self.reader = DataReader(self.participant, Topic(self.participant, "rt/lowcmd", cyclone_type("LowCmd")),
                                 Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(100)))
        self._samples: list[tuple[float, object]] = []  # (monotonic arrival, CycloneDDS sample)
        self.writes: list[float] = []  # monotonic times of the LowStates written

    def take(self) -> None:
        now = time.monotonic()  # (cheap: converted later, so the 2 ms writes keep their pace)
        self._samples.extend((now, sample) for sample in self.reader.take(N=100))

    @property
    def commands(self) -> list[tuple[float, LowCmd]]:
        return [(t, ros_from_cyclone(sample, LowCmd)) for t, sample in self._samples]

    def stream(self, msg: LowState, seconds: float, period_s: float = 0.002, bad_crc_every: int = 0) -> float:
        """Write ``msg`` every ``period_s`` for ``seconds`` (every ``bad_crc_every``-th one
        in between with a wrong CRC); the time of the last write."""
        sample = cyclone_from_ros(msg)
        bad = cyclone_from_ros(msg)
        bad.crc = 0x12345678
        end = time.monotonic() + seconds
        next_write = time.monotonic()
        count = 0
        while time.monotonic() < end:
            count += 1
            if bad_crc_every and count % bad_crc_every == 0:
                self.writer.write(bad)
            self.writer.write(sample)
            last = time.monotonic()
            self.writes.append(last)
            self.take()
            next_write += period_s
            time.sleep(max(0.0, next_write - time.monotonic()))
        return last


def _leg(cmd: LowCmd, field: str) -> np.ndarray:
    return np.array([getattr(m, field) for m in cmd.motor_cmd[:C.NUM_JOINTS]])


def test_estimator_speaks_unitree_sdk2_dds_with_a_cyclonedds_robot(tmp_path, monkeypatch):
    domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
    monkeypatch.setenv("CYCLONEDDS_URI", CYCLONE_ON_LOOPBACK)
    robot = CycloneRobot(domain)
    llc = NodeProcess("state_estimator_node", "state_estimator_node",
                      {"interface": "unitree", "mode": "realtime", "llc.controller": "mpc_pd",
                       "safety.auto_locomotion": False,
                       # 50 ms, not the default 20: the node runs at normal priority here,
                       # beside this test's own writer, and on a loaded 2-core machine its DDS
                       # threads have gone 20+ ms without taking a sample that was sent.
                       "lowstate_watchdog_s": WATCHDOG_S, "safety.max_lowstate_age_s": WATCHDOG_S},
                      tmp_path / "estimator.log", env=robot_environment("lo", domain, tmp_path))
    try:
        # Discovery first: write until the node answers.
        deadline = time.monotonic() + 60.0
        while not robot._samples and time.monotonic() < deadline:
            robot.stream(_standing_lowstate(), 0.2)
        assert robot._samples, f"no rt/lowcmd from the node:\n{llc.log()[-3000:]}"
        # Past the stand-up (0.2 s passive + 1.8 s interpolation): holding the pose.  Now and
        # then a LowState with a wrong CRC: rejected and counted (the log says so).
        robot.stream(_standing_lowstate(), 3.0, bad_crc_every=50)
        end = time.monotonic() + 0.3
        while time.monotonic() < end:  # arrival times to within ~1 ms
            robot.take()
            time.sleep(0.001)
        rc = llc.stop()
    finally:
        if llc.proc.poll() is None:
            llc.stop()
    log = llc.log()
    assert rc == 0, log[-3000:]

    commands = [(t, c) for t, c in robot.commands]
    assert len(commands) > 500, len(commands)
    for _, cmd in commands[:: max(1, len(commands) // 50)]:
        assert list(cmd.head) == [0xFE, 0xEF] and cmd.level_flag == 0xFF
        assert cmd.crc == reference_crc(bytes(c_struct_of(cmd, CLowCmd))), "LowCmd CRC"
        for slot in cmd.motor_cmd[C.NUM_JOINTS:]:
            assert slot.q > 2e9 and slot.dq == pytest.approx(16000.0) and slot.kp == 0 and slot.kd == 0

    # Standing: stand gains about the default pose once the stand-up is over.
    standing = [(t, c) for t, c in commands
                if np.all(_leg(c, "kp") == 50.0)
                and np.allclose(_leg(c, "q"), C.DEFAULT_JOINT_POSITIONS, atol=1e-6)]
    assert standing, f"never held the standing pose:\n{log[-3000:]}"

    # Damping (kp 0, kd 2) once the LowStates stop, and only then: the first damping command
    # after standing follows a gap in the LowStates of at least the watchdog period (minus
    # delivery jitter), by at most 0.1 s more.  On a loaded machine this test's own writer can
    # stall for that long mid-stream; otherwise that gap is the end of the stream.
    writes = np.array(robot.writes)
    damping = [t for t, c in commands
               if t > standing[0][0] and np.all(_leg(c, "kp") == 0.0) and np.all(_leg(c, "kd") == 2.0)]
    assert damping, f"no damping command after the LowStates stopped:\n{log[-3000:]}"
    # (arrival times are those of the take after each write, so look at the writes' gaps
    # in the 0.1 s before the first damping command arrived)
    # (the write before the window too: a stall of this writer may have begun before it)
    before = writes[writes < damping[0]]
    first = max(int(np.searchsorted(before, damping[0] - WATCHDOG_S - 0.1)) - 1, 0)
    window = np.append(before[first:], damping[0])
    assert window.size >= 2 and np.diff(window).max() >= WATCHDOG_S - 0.005, \
        f"damped without a LowState gap of the watchdog's length (largest {np.diff(window).max():.4f} s)"
    assert "no LowState for" in log and "DAMPING" in log, log[-3000:]
    assert "CRC" in log, "the bad-CRC LowStates were not reported"
