"""Closed loop through the whole ROS stack: ``bringup.py --controller mpc_pd``.

The real bridge, estimator + LLC and CCMPC run as processes in lockstep; the
Go2 stands up from lying and trots at 0.5 m/s on flat ground.  The numbers
come from the run summary (ground truth of the bridge, never seen by the
controllers).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]


def _bringup(tmp_path: Path, *args: str, timeout: float = 600.0, output: list | None = None) -> dict:
    """Run bringup.py; its summary (and, into ``output``, its stdout)."""
    summary = tmp_path / "summary.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "bringup.py"), *args,
                          "--summary", str(summary)], capture_output=True, text=True,
                         timeout=timeout, check=False)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    if output is not None:
        output.append(run.stdout)
    return json.loads(summary.read_text())


FOXGLOVE_TOPICS = ("/tf", "/joint_states", "/robot_description", "/go2/ccmpc/markers")


@pytest.fixture(scope="module")
def trot_run(tmp_path_factory) -> tuple[dict, object]:
    """The 10 s trot, recorded, with a Foxglove client on its live view."""
    from harness import FoxgloveListener, free_port

    out = tmp_path_factory.mktemp("trot")
    port = free_port()
    listener = FoxgloveListener(port, FOXGLOVE_TOPICS, timeout=300.0).start()
    summary = _bringup(out, "--controller", "mpc_pd", "--duration", "10", "--record", str(out / "bag"),
                       "--foxglove", str(port))
    listener.join(10.0)
    return summary, listener


@pytest.fixture(scope="module")
def trot_summary(trot_run) -> dict:
    return trot_run[0]


def test_the_live_view_reaches_a_foxglove_client(trot_run):
    """bringup --foxglove: the client gets the model, /tf, /joint_states and the MPC markers."""
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from std_msgs.msg import String
    from tf2_msgs.msg import TFMessage

    listener = trot_run[1]
    assert listener.error is None and set(listener.received) == set(FOXGLOVE_TOPICS), (
        listener.error, sorted(listener.channels), sorted(listener.received))
    assert len(deserialize_message(listener.received["/joint_states"], JointState).name) == 12
    frames = {t.child_frame_id for t in deserialize_message(listener.received["/tf"], TFMessage).transforms}
    assert frames & {"base_link", "FR_hip", "FL_hip", "RR_hip", "RL_hip"}, frames
    assert "<robot" in deserialize_message(listener.received["/robot_description"], String).data


def test_mpc_pd_trots_without_falling(trot_summary):
    s = trot_summary
    assert s["controller"] == "mpc_pd" and s["mode"] == "lockstep"
    assert s["locomotion_start_s"] is not None and s["locomotion_start_s"] < 4.0
    assert s["fell"] is False
    assert s["duration_s"] == pytest.approx(10.0, abs=0.01)


def test_summary_carries_rmse_and_rates(trot_summary):
    s = trot_summary
    for key in ("rmse_vx", "rmse_vy", "rmse_wz", "estimator_vel_rmse", "mpc_cycle_ms_p50",
                "mpc_cycle_ms_p99", "rtf"):
        assert isinstance(s[key], float), key
    # Every tick has its MPC output and its LowCmd (500 Hz in sim time).
    assert s["mpc_rate_hz"] == pytest.approx(500.0, rel=0.02)
    assert s["llc_rate_hz"] == pytest.approx(500.0, rel=0.02)
    assert s["mpc_fallbacks"] == 0
    # The stack's targets: forward-velocity RMSE <= 0.10 m/s (measured 0.025-0.026 m/s over
    # 10 and 20 s) and estimator velocity RMSE <= 0.05 m/s (measured 0.016 m/s).
    assert s["rmse_vx"] <= 0.10
    assert s["estimator_vel_rmse"] <= 0.05


def test_the_ros_conventions_reach_a_recording(trot_summary):
    """What RViz or Foxglove need, as recorded during the run: odom -> base_link on /tf, the
    legs' frames from /joint_states (12 named joints) on /tf, the fixed frames on /tf_static
    and a URDF on /robot_description that pinocchio loads with the MJCF's mass."""
    import pinocchio as pin

    from go2_common import constants as C
    from go2_tools.bag_reader import BagReader

    with BagReader(Path(trot_summary["bag"])) as reader:
        def first(topic):
            return next(iter(reader.messages([topic]))).message

        joints = first("/joint_states")
        urdf = first("/robot_description").data
        static = {t.child_frame_id for t in first("/tf_static").transforms}
        frames = set()
        for message in reader.messages(["/tf"]):
            frames |= {(t.header.frame_id, t.child_frame_id) for t in message.message.transforms}
            if len(frames) >= 13:
                break
    assert list(joints.name) == list(C.JOINT_NAMES) and len(joints.position) == 12
    assert ("odom", "base_link") in frames and ("FR_thigh", "FR_calf") in frames
    assert {"FR_foot", "FL_foot", "RR_foot", "RL_foot", "imu"} <= static
    model = pin.buildModelFromXML(urdf)
    assert sum(i.mass for i in model.inertias) == pytest.approx(15.206408, rel=0.02)


def test_the_recorded_bag_is_complete_and_replays(trot_summary, tmp_path):
    from go2_tools.bag_reader import BagReader

    bag = Path(trot_summary["bag"])
    with BagReader(bag) as reader:
        assert reader.complete, reader.problems
        counts = {name: t.count for name, t in reader.topics.items()}
        stamps = [m.timestamp for m in reader.messages(["/go2/lowstate"])]
    # The stack's topics under bringup's namespace; the ROS-global ones at the root.
    for topic in ("/go2/lowstate", "/go2/lowcmd", "/go2/ccmpc/output", "/go2/state_estimate",
                  "/go2/sim/ground_truth", "/go2/controller/status", "/go2/ccmpc/markers",
                  "/clock", "/tf", "/tf_static", "/joint_states", "/robot_description"):
        assert counts.get(topic, 0) > 0, (topic, counts)
    # 10 s of sim time at 500 Hz; the recorder may join a little late.
    assert 4000 <= counts["/go2/lowstate"] <= 5100 and counts["/go2/lowcmd"] >= 4000
    assert stamps == sorted(stamps)

    ros2 = str(REPO_ROOT / "bin" / "ros2")
    player = subprocess.Popen([ros2, "bag", "play", str(bag), "--topics", "/go2/lowstate"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
    try:
        echo = subprocess.run([ros2, "topic", "echo", "/go2/lowstate", "--once", "--field", "tick"],
                              capture_output=True, text=True, timeout=60, check=False)
    finally:
        player.terminate()
        player.wait(timeout=20)
    assert echo.returncode == 0, echo.stdout + echo.stderr
    assert int(echo.stdout.split()[0]) >= 0


def test_realtime_mode_runs_to_the_wall_clock_and_reports_deadline_misses(tmp_path):
    """Realtime: the bridge paces physics to the wall clock and the summary counts the
    deadline misses of the LLC and the MPC.  How many there are depends on the machine and
    its load (scripts/bench_stack.py measures them), so only the bookkeeping is checked."""
    output: list[str] = []
    from harness import require_realtime_speed

    require_realtime_speed()
    s = _bringup(tmp_path, "--controller", "mpc_pd", "--mode", "realtime", "--duration", "4",
                 output=output)
    assert s["mode"] == "realtime"
    # --cpu-affinity auto (the default): the MPC on a CPU of its own, the bridge and the
    # estimator on another, and each node says it pinned itself there.
    cpus = sorted(os.sched_getaffinity(0))
    if len(cpus) >= 2:
        assert s["cpu_affinity"] == {"bridge": [cpus[0]], "estimator": [cpus[0]], "ccmpc": [cpus[1]]}, s
        for name, node, cpu in (("bridge", "sim_bridge", cpus[0]), ("estimator", "state_estimator", cpus[0]),
                                ("ccmpc", "ccmpc", cpus[1])):
            # (the log prefix is the process: "[bridge+estimator]" where they are composed)
            assert re.search(rf"\[(?:\w+\+)*{name}(?:\+\w+)*\] .*\[go2\.{node}\]: (?:thread )?pinned to CPU\(s\) "
                             rf"\[{cpu}\]", output[0]), name
    else:
        assert s["cpu_affinity"] == {}
    d = s["deadline_misses_detail"]
    # 4 s at 500 Hz; the bridge counts the ticks it stepped.  (On a loaded machine the
    # robot may fall -- realtime depends on the load -- which ends the run early and leaves
    # the counts of the bridge's last once-per-second report.)
    if s["fell"]:
        assert 900 <= d["ticks"] <= 2005, d
    else:
        assert d["ticks"] == pytest.approx(2000, abs=5), d
    # The estimator counts the MPC's misses up to its last once-per-second report.
    assert 1000 <= d["llc_ticks"] <= d["ticks"] + 5, (d, s["bridge"])
    for key, of in (("lowcmd_late", d["ticks"]), ("mpc_late", d["llc_ticks"]),
                    ("bridge_overruns", d["ticks"])):
        assert 0 <= d[key] <= of, (key, d)
        assert d[f"{key}_pct"] == pytest.approx(100.0 * d[key] / of, abs=1e-3), (key, d)
    assert s["deadline_misses"] == d["lowcmd_late"], (s["deadline_misses"], d)
    # Wall time the bridge gave up after a hold-up (no fast-forward): counted and said.
    assert d["bridge_lost_ticks"] >= 0
    assert (d["bridge_lost_ticks"] > 0) == bool(re.search(r"\[bridge\] .*gave up \d+ ticks of wall time", output[0])), \
        (d, output[0][-3000:])
    # Paced to the wall clock: never faster than real time (a loaded machine runs slower).
    assert 0.3 < s["rtf"] <= 1.05, s
    assert s["llc_rate_hz"] > 200 and s["mpc_rate_hz"] > 100, (s, output[0][-3000:])


def test_the_composed_default_and_a_process_per_node_give_the_same_run(trot_summary, tmp_path):
    """The default composes the bridge and the LLC (threads of one node container); with
    ``--compose none`` each node is a process. Lockstep runs are deterministic, so the
    two runs must be the same, to the bit."""
    separate = _bringup(tmp_path, "--controller", "mpc_pd", "--duration", "10", "--compose", "none")
    for key in ("rmse_vx", "rmse_vy", "rmse_wz", "progress_m", "heading_drift_deg", "estimator_vel_rmse"):
        assert separate[key] == trot_summary[key], key
    assert separate["bridge"]["tick"] == trot_summary["bridge"]["tick"] == 5000
    # Composed, each node's thread and the container's shared threads have their own CPU entry.
    assert {"bridge", "estimator", "bridge+estimator", "ccmpc"} <= set(trot_summary["node_cpu_cores"])
    assert trot_summary["node_cpu_cores"]["bridge+estimator"] < trot_summary["node_cpu_cores"]["estimator"]
    assert "bridge+estimator" not in separate["node_cpu_cores"]
