"""Robot mode end to end, without a robot: ``bringup.py --robot go2`` against the project's
bridge in unitree mode (``scripts/unitree_sim.py``, the stand-in for Unitree's simulator),
on a DDS domain of its own over ``lo``; and a crashed MPC in simulation.

What a robot would see: unitree_sdk2's rt/lowstate and rt/lowcmd only (the stack reads no
ground truth; the simulator's own final base position, from its log, checks the walk).
"""

from __future__ import annotations

import ast
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from go2_common.robot_network import robot_environment

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]
PYTHON = sys.executable


class _Lines:
    """A child's stdout, read line by line in a thread (the test acts on time, not on lines)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.lines: list[str] = []
        self._thread = threading.Thread(target=lambda: self.lines.extend(proc.stdout), daemon=True)
        self._thread.start()

    def seen(self, text: str) -> bool:
        return any(text in line for line in list(self.lines))

    def text(self) -> str:
        self._thread.join(timeout=30)
        return "".join(self.lines)


def _domain() -> int:
    """A domain of this test's own, next to the suite's (scripts/test.py picks 100-199)."""
    return 200 + int(os.environ.get("ROS_DOMAIN_ID", "0")) % 30


def _bridge_report(log: str) -> dict:
    """The simulator's final report (its "stopped: {...}" line)."""
    match = re.findall(r"stopped: (\{.*\})", log)
    assert match, log[-3000:]
    return ast.literal_eval(match[-1])


#: Runs tried before the robot-mode tests give up: a realtime run on the shared 2-core CI
#: machine can lose its MPC deadline for tens of ms (docs/realtime.md), and the LLC then
#: damps -- correctly, but it says nothing about the interface under test.  Only such a
#: timing stop ("... stale") is retried; any other outcome is final.
ATTEMPTS = 3


#: The LLC's LowState watchdog in these runs, ms. The robot here is a Python process on the
#: same 2 cores as the stack (the Go2's firmware sends every 2 ms); its LowStates came
#: 23 ms apart now and then, and the default 20 ms watchdog damped a walk that the
#: interface carried well. The watchdog itself is tested in tests/nodes/test_unitree_dds.py.
LOWSTATE_TIMEOUT_MS = 60


def _timing_stop(summary: dict) -> bool:
    stop = summary.get("safety_stop")
    return stop is not None and "stale" in stop["reason"]


def _robot_attempt(out: Path, domain: int) -> tuple:
    sim = subprocess.Popen([PYTHON, str(REPO_ROOT / "scripts" / "unitree_sim.py"), "--domain-id", str(domain)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    summary_path = out / "summary.json"
    try:
        time.sleep(2.0)
        assert sim.poll() is None, sim.stdout.read()
        bringup = subprocess.Popen(
            [PYTHON, str(REPO_ROOT / "scripts" / "bringup.py"), "--robot", "go2", "--network-interface", "lo",
             "--domain-id", str(domain), "--autostart", "--duration", "24", "--controller", "mpc_pd",
             "--lowstate-timeout-ms", str(LOWSTATE_TIMEOUT_MS), "--summary", str(summary_path)],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        out_lines = _Lines(bringup)
        service_out, called_at = None, None
        started = None
        while bringup.poll() is None:
            time.sleep(0.1)
            if started is None and out_lines.seen("HOLD -> LOCOMOTION"):
                started = time.monotonic()
            if started is not None and service_out is None and time.monotonic() - started > 13.0:
                called_at = time.monotonic() - started
                call = subprocess.run(
                    [str(REPO_ROOT / "bin" / "ros2"), "service", "call", "/go2/state_estimator/damp",
                     "std_srvs/srv/Trigger", "--timeout", "40"],
                    capture_output=True, text=True, timeout=90,
                    env={**os.environ, **robot_environment("lo", domain, out)})
                service_out = call.stdout + call.stderr
                called_at = (called_at, time.monotonic() - started)
        code = bringup.wait(timeout=120)
    finally:
        sim.send_signal(signal.SIGINT)
        sim_log = sim.communicate(timeout=30)[0]
    stdout = out_lines.text()
    assert code == 0, stdout[-4000:]
    return json.loads(summary_path.read_text()), stdout, _bridge_report(sim_log), service_out, called_at


@pytest.fixture(scope="module")
def robot_run(tmp_path_factory):
    """24 s of robot mode (mpc_pd, --autostart); the test calls the LLC's damp service once
    the robot has walked 13 s.  (mpc_pd, not ours: on the 2-core CI machine the policy's
    action goes stale in realtime now and then, docs/realtime.md; a robot's computer has
    the cores for it.)  Returns (summary, bringup stdout, simulator report, damp service
    output, (start, end) of that call in wall seconds after locomotion began)."""
    from harness import require_realtime_speed  # noqa: PLC0415

    domain = _domain()
    stops = []
    for attempt in range(ATTEMPTS):
        require_realtime_speed()
        result = _robot_attempt(tmp_path_factory.mktemp(f"robot{attempt}"), domain)
        summary = result[0]
        stop = summary.get("safety_stop")
        walked_into_stop = stop is not None and result[4] is not None and \
            stop["t_s"] - summary["locomotion_start_s"] >= result[4][0] - 1.0
        if not _timing_stop(summary) or walked_into_stop:
            return result
        stops.append(stop["reason"])
        print(f"robot-mode attempt {attempt + 1}: timing stop ({stop['reason']}); again")
    pytest.fail(f"every robot-mode run ended in a timing stop: {stops}")


def test_robot_mode_stands_up_and_walks_5_m(robot_run):
    summary, stdout, report, _, _ = robot_run
    assert summary["robot"] == "go2" and summary["interface"] == "unitree"
    assert summary["pose_source"] == "estimator" and summary["mode"] == "realtime"
    assert "Figures from the state estimator" in stdout
    assert "rt/lowstate arrives" in stdout
    assert summary["locomotion_start_s"] is not None
    assert summary["fell"] is False, stdout[-3000:]
    # As the robot estimated it, and as the simulator measured it (the stack never saw that).
    assert summary["progress_m"] >= 5.0, summary["progress_m"]
    assert report["base_x_m"] ** 2 + report["base_y_m"] ** 2 >= 5.0 ** 2, report
    assert report["crc_rejects"] == 0 and report["rejected_commands"] == 0, report


def test_damp_service_damps_the_walking_robot(robot_run):
    summary, stdout, report, service_out, called_at = robot_run
    assert service_out is not None and "success=True" in service_out, service_out
    stop = summary["safety_stop"]
    assert stop is not None and "damp requested (service)" in stop["reason"], summary["controller_states"]
    # The stop is the test's call (13 s into the walk; the CLI, a normal process beside the
    # realtime stack, may take seconds to discover the service), not bringup's own at the end.
    into_walk = stop["t_s"] - summary["locomotion_start_s"]
    assert called_at[0] - 1.0 < into_walk < called_at[1] + 1.0, (stop, called_at)
    assert report["base_z_m"] < 0.2, report  # damped, it lay down


def test_a_crashed_mpc_ends_in_damping_and_bringup_exits_by_itself(tmp_path):
    """Lockstep simulation, mpc_pd: SIGKILL the CCMPC 4 s (wall) into the walk.  bringup sees
    the crash and asks the LLC to damp, which it does once its wait for the dead MPC's input
    times out (2 s; the LLC also finds the MPC gone by itself once DDS drops the dead
    process's endpoints, ~10 s later); bringup keeps the bridge and the LLC up until the
    robot lies down, then exits by itself.  (Lockstep: the outcome does not depend on the
    CI machine's speed.)"""
    summary_path = tmp_path / "summary.json"
    bringup = subprocess.Popen(
        [PYTHON, str(REPO_ROOT / "scripts" / "bringup.py"), "--controller", "mpc_pd", "--duration", "60",
         "--summary", str(summary_path)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, start_new_session=True)
    out_lines, started, killed = _Lines(bringup), None, False
    while bringup.poll() is None and not killed:
        time.sleep(0.1)
        if started is None and out_lines.seen("HOLD -> LOCOMOTION"):
            started = time.monotonic()
        if started is not None and time.monotonic() - started > 4.0:
            pids = subprocess.run(["pgrep", "-f", "ccmpc_node/ccmpc_node"], capture_output=True,
                                  text=True).stdout.split()
            assert pids, "no CCMPC process"
            for pid in pids:
                os.kill(int(pid), signal.SIGKILL)
            killed = True
    code = bringup.wait(timeout=300)
    stdout = out_lines.text()
    assert killed, stdout[-3000:]
    assert code == 1, stdout[-3000:]
    assert "node crashed: ccmpc" in stdout and "the LLC damps the motors" in stdout, stdout[-3000:]
    assert "the robot is down" in stdout, stdout[-3000:]
    summary = json.loads(summary_path.read_text())
    stop = summary["safety_stop"]
    assert stop is not None and stop["reason"] in ("damp requested (service)", "MPC node gone "
                                                   "(no publisher on /go2/ccmpc/output)"), summary["controller_states"]
    assert stop["t_s"] > summary["locomotion_start_s"] + 0.5, stop  # after the kill, not before
    assert summary["fell"] is False or summary["fall_time_s"] >= stop["t_s"], summary
    # It ended long before the 60 s: bringup did not wait for the simulation to finish.
    assert summary["duration_s"] < 40.0, summary["duration_s"]
