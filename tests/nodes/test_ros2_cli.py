"""The project's ``ros2`` command (bin/ros2 -> go2_tools.ros2cli) over real DDS and processes.

A talker process (tests/nodes/cli_talker.py) publishes go2_msgs/LowState at 200 Hz and a
std_msgs/String at 20 Hz.  To keep the module short, independent commands run
concurrently (module fixtures start them together; each test checks one output):

* graph commands: ``topic list -t``, ``node list``, ``topic info [-v]``, ``topic echo``
  (``--once``, ``--field``, ``--csv``), ``topic hz``, ``topic pub`` -> ``topic echo``;
* recorders, all at once: ``bag record -a`` (mcap) stopped by SIGINT while a topic that
  appears only after the start is published, ``bag record -s sqlite3`` stopped by
  SIGTERM, and an mcap recorder that is SIGKILLed;
* ``bag play --loop --remap`` with a ``topic echo`` on the remapped topic.

What a SIGKILLed recorder leaves (checked below): the storage file with everything up to
its last flush (0.5 s) and no metadata.yaml / mcap footer; ``bag info`` reports what is
recoverable (with a warning) and ``bag reindex`` turns it into a complete bag.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytest.importorskip("rclpy", reason="needs the ROS environment (run via scripts/test.py)")
pytest.importorskip("go2_msgs.msg")

from harness import end_helper  # noqa: E402

pytestmark = pytest.mark.dds

REPO = Path(__file__).resolve().parents[2]
ROS2 = REPO / "bin" / "ros2"
TALKER = Path(__file__).with_name("cli_talker.py")
LOWSTATE, CHATTER = "/cli/lowstate", "/cli/chatter"


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["GO2_ROS2CLI"] = "builtin"  # test this implementation even next to a native ROS
    env["PYTHONUNBUFFERED"] = "1"
    return env


class Proc:
    """A child process whose stdout is collected line by line in the background."""

    def __init__(self, *args: str, cwd: Path | None = None, merge_stderr: bool = False) -> None:
        command = [str(ROS2), *args] if not args[0].endswith(".py") else [sys.executable, *args]
        self.args = args
        self.popen = subprocess.Popen(
            command, stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT if merge_stderr else subprocess.PIPE,
            text=True, env=_env(), cwd=cwd)
        self.lines: list[str] = []
        self.stderr = ""
        self._out = threading.Thread(target=self._read, daemon=True)
        self._err = threading.Thread(target=self._read_err, daemon=True)
        self._out.start()
        self._err.start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.append(line.rstrip("\n"))

    def _read_err(self) -> None:
        if self.popen.stderr is not None:
            self.stderr = self.popen.stderr.read()

    def wait_for(self, predicate, timeout: float) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate(self):
                return True
            if self.popen.poll() is not None:
                self._out.join(2)
                return predicate(self)
            time.sleep(0.05)
        return False

    def finish(self, timeout: float = 20.0, sig: int | None = None) -> int:
        if sig is not None and self.popen.poll() is None:
            self.popen.send_signal(sig)
        try:
            code = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.popen.kill()
            self.popen.wait()
            raise AssertionError(f"ros2 {' '.join(self.args)} did not end within {timeout} s; "
                                 f"stdout: {self.text}")
        self._out.join(5)
        self._err.join(5)
        return code

    @property
    def text(self) -> str:
        return "\n".join(self.lines)


def ros2(*args: str, timeout: float = 30.0) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROS2), *args], capture_output=True, text=True, env=_env(),
                          timeout=timeout)


@pytest.fixture(scope="module")
def talker():
    proc = Proc(str(TALKER))
    try:
        assert proc.wait_for(lambda p: "ready" in p.lines, 20), proc.stderr
        yield proc
    finally:
        end_helper(proc.popen, sig=signal.SIGINT)  # a helper: killed if its DDS exit hangs


# ----------------------------------------------------------------------------- graph commands


@pytest.fixture(scope="module")
def graph(talker):
    """Start the graph commands together; returns name -> finished Proc."""
    procs = {
        "list": Proc("topic", "list", "-t"),
        "nodes": Proc("node", "list"),
        "info": Proc("topic", "info", "/cli/counted"),
        "info_v": Proc("topic", "info", "-v", "/cli/counted"),
        "echo_chatter": Proc("topic", "echo", "--once", CHATTER),
        "echo_lowstate": Proc("topic", "echo", LOWSTATE, "go2_msgs/msg/LowState", "--once"),
        "echo_field": Proc("topic", "echo", LOWSTATE, "--once", "--field", "motor_state.3.q"),
        "echo_csv": Proc("topic", "echo", LOWSTATE, "--once", "--csv", "--field", "foot_force"),
        # The default window (10000) averages over the whole measurement (>= 3 s), which
        # keeps the check meaningful when other jobs load this 2-core machine.
        "hz": Proc("topic", "hz", LOWSTATE),
        "echo_pub": Proc("topic", "echo", "/cli/pubtest", "std_msgs/msg/String", "--once",
                         "--timeout", "25"),
    }
    procs["pub"] = Proc("topic", "pub", "/cli/pubtest", "std_msgs/msg/String",
                        "{data: from pub}", "-t", "3", "-r", "10", "--max-wait-time-secs", "25")
    codes = {}
    hz = procs["hz"]
    hz.wait_for(lambda p: sum("average rate" in ln for ln in p.lines) >= 3, 20)
    codes["hz"] = hz.finish(20, signal.SIGINT)  # > the 10 s teardown limit
    for name, proc in procs.items():
        if name != "hz":
            codes[name] = proc.finish(30)
    return procs, codes


def test_topic_list_shows_types(graph):
    procs, codes = graph
    assert codes["list"] == 0, procs["list"].stderr
    assert f"{LOWSTATE} [go2_msgs/msg/LowState]" in procs["list"].lines
    assert f"{CHATTER} [std_msgs/msg/String]" in procs["list"].lines


def test_node_list(graph):
    procs, codes = graph
    assert codes["nodes"] == 0
    assert "/cli_talker" in procs["nodes"].lines
    assert not any(name.rsplit("/", 1)[-1].startswith("_") for name in procs["nodes"].lines)


def test_topic_info_counts_endpoints(graph):
    procs, codes = graph
    assert codes["info"] == 0, procs["info"].stderr
    assert procs["info"].lines == ["Type: std_msgs/msg/String", "Publisher count: 1",
                                   "Subscription count: 1"]
    verbose = procs["info_v"].text
    assert "Publisher count: 1" in verbose and "Subscription count: 1" in verbose
    assert "Node name: cli_talker" in verbose and "Endpoint type: SUBSCRIPTION" in verbose
    assert "Endpoint type: PUBLISHER" in verbose and "Reliability: RELIABLE" in verbose
    assert re.search(r"Topic type hash: RIHS01_[0-9a-f]{64}", verbose)


def test_echo_once_prints_yaml(graph):
    procs, codes = graph
    assert codes["echo_chatter"] == 0, procs["echo_chatter"].stderr
    lines = procs["echo_chatter"].lines
    assert len(lines) == 2 and re.fullmatch(r"data: hello \d+", lines[0]) and lines[1] == "---"
    text = procs["echo_lowstate"].text
    assert codes["echo_lowstate"] == 0
    assert text.startswith("header:\n  stamp:\n    sec: ")
    assert "  frame_id: base\ntick: " in text
    assert "foot_force:\n- 10.0\n- 20.0\n- 30.0\n- 40.0\n---" in text
    assert "- mode: 1\n  q: 0.30000001192092896\n" in text  # motor_state[3]
    assert text.count("---") == 1


def test_echo_field_and_csv(graph):
    procs, codes = graph
    assert codes["echo_field"] == 0 and procs["echo_field"].lines == ["0.30000001192092896", "---"]
    assert codes["echo_csv"] == 0 and procs["echo_csv"].lines == ["10.0,20.0,30.0,40.0"]


def test_hz_reports_about_200(graph):
    procs, codes = graph
    rates = [float(m.group(1)) for m in re.finditer(r"average rate: ([0-9.]+)", procs["hz"].text)]
    assert codes["hz"] == 0 and rates, procs["hz"].text + procs["hz"].stderr
    assert 160.0 <= rates[-1] <= 240.0, procs["hz"].text
    assert re.search(r"\tmin: [0-9.]+s max: [0-9.]+s std dev: [0-9.]+s window: \d+",
                     procs["hz"].text)


def test_pub_reaches_echo(graph):
    procs, codes = graph
    assert codes["pub"] == 0, procs["pub"].stderr
    assert "publishing #3: std_msgs.msg.String(data='from pub')" in procs["pub"].text
    assert codes["echo_pub"] == 0 and procs["echo_pub"].lines == ["data: from pub", "---"]


# ----------------------------------------------------------------------------- no DDS needed


def test_interface_show_prints_the_msg_file():
    result = ros2("interface", "show", "go2_msgs/msg/LowState")
    assert result.returncode == 0, result.stderr
    own = (REPO / "src" / "go2_msgs" / "msg" / "LowState.msg").read_text().splitlines()
    out = result.stdout.splitlines()
    assert [ln for ln in out if not ln.startswith("\t")] == [ln.rstrip() for ln in own]
    assert "\tbuiltin_interfaces/Time stamp" in out and "\tfloat32 q" in out  # nested, indented
    missing = ros2("interface", "show", "go2_msgs/msg/Nope")
    assert missing.returncode == 1 and "MpcOutput" in missing.stderr


def test_run_finds_ament_executables_and_explains_missing_ones():
    missing = ros2("run", "go2_tools", "no_such_tool")
    assert missing.returncode == 1
    assert "No executable found" in missing.stderr and "plot_bag" in missing.stderr
    nopkg = ros2("run", "no_such_package", "x")
    assert nopkg.returncode == 1 and "Package 'no_such_package' not found" in nopkg.stderr
    found = ros2("run", "go2_tools", "plot_bag", "--help")
    assert found.returncode == 0 and "usage: plot_bag" in found.stdout


def test_unknown_topic_is_an_error():
    result = ros2("topic", "info", "/cli/does_not_exist", "--spin-time", "0.5")
    assert result.returncode == 1 and "Unknown topic '/cli/does_not_exist'" in result.stderr


# ----------------------------------------------------------------------------- bags


def test_record_to_an_unwritable_place_is_a_clear_error(tmp_path):
    (tmp_path / "file").write_text("not a directory")
    out = ros2("bag", "record", "-a", "-o", str(tmp_path / "file" / "bag"))
    assert out.returncode == 1, out.stdout + out.stderr
    assert "cannot write the bag" in out.stderr and "Traceback" not in out.stdout + out.stderr


def _subscribed(proc: Proc, topics) -> bool:
    return all(f"Subscribed to topic '{t}'" in proc.text for t in topics)


def _recorder(*args: str, cwd: Path) -> Proc:
    """``ros2 bag record``; its log (stderr) is merged into the collected lines."""
    return Proc("bag", "record", *args, cwd=cwd, merge_stderr=True)


@pytest.fixture(scope="module")
def bags(talker, tmp_path_factory):
    """Record with three recorders at once; returns (directory, recorder logs, exit codes)."""
    root = tmp_path_factory.mktemp("bags")
    rec = {
        "mcap": _recorder("-a", "-o", "all_mcap", cwd=root),
        "sqlite3": _recorder(LOWSTATE, CHATTER, "-s", "sqlite3", "-o", "sq", cwd=root),
        "killed": _recorder(LOWSTATE, "-o", "killed", cwd=root),
    }
    needs = {"mcap": (LOWSTATE, CHATTER), "sqlite3": (LOWSTATE, CHATTER), "killed": (LOWSTATE,)}
    for name, proc in rec.items():
        assert proc.wait_for(lambda p, n=name: _subscribed(p, needs[n]), 20), proc.text
    # A topic that appears after the recorders started (-a must pick it up).
    late = Proc("topic", "pub", "/cli/late", "std_msgs/msg/String", "{data: late}", "-r", "20")
    late_seen = rec["mcap"].wait_for(lambda p: _subscribed(p, ["/cli/late"]), 20)
    time.sleep(2.0)
    late.finish(20, signal.SIGINT)
    codes = {"mcap": rec["mcap"].finish(20, signal.SIGINT),
             "sqlite3": rec["sqlite3"].finish(20, signal.SIGTERM),
             "killed": rec["killed"].finish(20, signal.SIGKILL)}
    return root, rec, codes, late_seen


def test_record_mcap_sigint_readable_by_rosbags_and_mcap(bags):
    from mcap.reader import make_reader
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_types_from_msg

    root, rec, codes, late_seen = bags
    assert codes["mcap"] == 0, rec["mcap"].text
    assert late_seen, "the -a recorder did not subscribe to a topic that appeared later"
    bag = root / "all_mcap"
    assert (bag / "metadata.yaml").exists()
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts[LOWSTATE] >= 200, counts  # >= 1 s at 200 Hz (recorded ~2.5 s)
        assert counts[CHATTER] >= 20 and counts["/cli/late"] >= 5, counts
        lowstate = next(c for c in reader.connections if c.topic == LOWSTATE)
        assert "MSG: go2_msgs/MotorState" in lowstate.msgdef.data
        stamps = [t for _, t, _ in reader.messages([lowstate])]
        assert stamps == sorted(stamps)
    with open(next(bag.glob("*.mcap")), "rb") as stream:
        reader = make_reader(stream)
        summary = reader.get_summary()
        schema = next(s for s in summary.schemas.values() if s.name == "go2_msgs/msg/LowState")
        assert schema.encoding == "ros2msg" and b"MotorState[12] motor_state" in schema.data
        # the schema alone is enough to decode (what tools without go2_msgs do)
        assert "go2_msgs/msg/MotorState" in get_types_from_msg(schema.data.decode(),
                                                               "go2_msgs/msg/LowState")
        channel_ids = {c.id: c.topic for c in summary.channels.values()}
        per_topic: dict[str, list[int]] = {}
        for _schema, channel, message in reader.iter_messages():
            per_topic.setdefault(channel_ids[channel.id], []).append(message.log_time)
    assert len(per_topic[LOWSTATE]) == counts[LOWSTATE]
    assert all(b >= a for a, b in zip(per_topic[LOWSTATE], per_topic[LOWSTATE][1:]))


def test_recorded_messages_in_order(bags):
    from go2_tools.bag_reader import BagReader

    root, _rec, _codes, _ = bags
    with BagReader(root / "all_mcap") as bag:
        ticks = [m.message.tick for m in bag.messages([LOWSTATE])]
    assert all(b > a for a, b in zip(ticks, ticks[1:]))  # receive order = publish order
    assert ticks[-1] - ticks[0] + 1 >= len(ticks) * 0.9  # few losses


def test_bag_info_prints_counts(bags):
    root, _rec, _codes, _ = bags
    result = ros2("bag", "info", str(root / "all_mcap"))
    assert result.returncode == 0, result.stderr
    assert "Storage id:        mcap" in result.stdout
    match = re.search(rf"Topic: {LOWSTATE} \| Type: go2_msgs/msg/LowState \| Count: (\d+) \|",
                      result.stdout)
    assert match and int(match.group(1)) >= 200
    assert re.search(r"Messages:\s+\d+", result.stdout)


def test_record_sqlite3_sigterm(bags):
    from go2_tools.bag_reader import BagReader

    root, rec, codes, _ = bags
    assert codes["sqlite3"] == 0, rec["sqlite3"].text
    assert (root / "sq" / "metadata.yaml").exists() and (root / "sq" / "sq.db3").exists()
    with BagReader(root / "sq") as bag:
        assert bag.complete and bag.storage_id == "sqlite3"
        assert bag.topics[LOWSTATE].count >= 200 and bag.topics[CHATTER].count >= 20
        chatter = [m.message.data for m in bag.messages([CHATTER])]
    assert all(text.startswith("hello ") for text in chatter)


def test_killed_recorder_is_recoverable(bags):
    from go2_tools.bag_reader import BagReader

    root, rec, codes, _ = bags
    assert codes["killed"] == -signal.SIGKILL
    killed = root / "killed"
    assert not (killed / "metadata.yaml").exists()  # never written: the process died
    info = ros2("bag", "info", str(killed))
    assert info.returncode == 0 and "not closed properly" in info.stderr
    count = int(re.search(rf"Topic: {LOWSTATE} .*\| Count: (\d+)", info.stdout).group(1))
    assert count >= 150  # everything up to the last flush (<= 0.5 s before the kill)
    assert ros2("bag", "reindex", str(killed)).returncode == 0
    with BagReader(killed) as bag:
        assert bag.complete and bag.topics[LOWSTATE].count == count


def test_play_republishes(bags):
    root, _rec, _codes, _ = bags
    echo = Proc("topic", "echo", "/replay/lowstate", "go2_msgs/msg/LowState", "--once",
                "--field", "tick", "--timeout", "25")
    play = Proc("bag", "play", str(root / "all_mcap"), "--loop", "-r", "2",
                "--topics", LOWSTATE, "--remap", f"{LOWSTATE}:=/replay/lowstate")
    try:
        assert echo.finish(30) == 0, echo.stderr
    finally:
        play_code = play.finish(15, signal.SIGINT)
    assert re.fullmatch(r"\d+", echo.lines[0]) and echo.lines[1] == "---"
    assert play_code == 0, play.stderr
    assert "played" in play.stderr or play.popen.returncode == 0


# ----------------------------------------------------------------------------- param


def test_param_get_set_dump_against_a_running_ccmpc(tmp_path):
    """`ros2 param` through the node's parameter services: a live parameter changes, a
    structural one is refused with the reason (exit 1), and dump is the YAML of a params file."""
    from harness import NodeProcess

    node = NodeProcess("ccmpc_node", "ccmpc_node", {}, tmp_path / "ccmpc.log")
    try:
        got = ros2("param", "get", "/ccmpc", "chance.alpha", "--timeout", "60", timeout=120)
        assert got.returncode == 0 and got.stdout.strip() == "Double value is: 0.95", got.stdout + got.stderr
        assert ros2("param", "set", "/ccmpc", "chance.alpha", "0.99", timeout=120).stdout.strip() \
            == "Set parameter successful"
        assert ros2("param", "get", "/ccmpc", "chance.alpha", timeout=120).stdout.strip() == "Double value is: 0.99"
        refused = ros2("param", "set", "/ccmpc", "mpc.horizon", "12", timeout=120)
        assert refused.returncode == 1 and "read-only parameter: mpc.horizon" in refused.stdout, refused.stdout
        described = ros2("param", "describe", "/ccmpc", "mpc.horizon", timeout=120).stdout
        assert "Type: integer" in described and "Read only: true" in described, described
        assert "read at start-up" in described
        live = ros2("param", "describe", "/ccmpc", "chance.alpha", timeout=120).stdout
        assert "Type: double" in live and "Read only" not in live and "applied while the node runs" in live
        dump = ros2("param", "dump", "/ccmpc", timeout=120)
        assert dump.returncode == 0 and "/ccmpc:\n  ros__parameters:\n" in dump.stdout
        assert "alpha: 0.99" in dump.stdout and "horizon: 10" in dump.stdout
    finally:
        node.stop()


def test_param_on_a_missing_node_is_a_clear_error():
    missing = ros2("param", "get", "/no_such_node", "x", "--timeout", "2")
    assert missing.returncode != 0 and "Node not found: /no_such_node" in missing.stderr + missing.stdout


# ----------------------------------------------------------------------------- service


def test_service_list_type_call_against_the_llc(tmp_path):
    """`ros2 service` on the LLC's operator services: listed (parameter services hidden
    unless -a), typed, and a call that the node answers and acts on."""
    from harness import NodeProcess

    node = NodeProcess("state_estimator_node", "state_estimator_node", {"llc.controller": "mpc_pd"},
                       tmp_path / "estimator.log")
    try:
        call = ros2("service", "call", "/state_estimator/e_stop", "std_srvs/srv/Trigger", "--timeout", "60",
                    timeout=120)
        assert call.returncode == 0, call.stdout + call.stderr
        assert "requester: making request: std_srvs.srv.Trigger_Request()" in call.stdout
        assert "success=True" in call.stdout and "latched until rearm" in call.stdout
        # (No LowState reaches this node, so nothing moves; the latch is the state machine's.)
        rearm = ros2("service", "call", "/state_estimator/rearm", "std_srvs/Trigger", timeout=120)
        assert rearm.returncode == 0 and "success=True" in rearm.stdout and "released" in rearm.stdout
        again = ros2("service", "call", "/state_estimator/rearm", "std_srvs/srv/Trigger", timeout=120)
        assert again.returncode == 0 and "success=False" in again.stdout  # answered: refused
        listed = ros2("service", "list", "-t", timeout=120).stdout.splitlines()
        assert "/state_estimator/damp [std_srvs/srv/Trigger]" in listed, listed
        assert not any("/get_parameters" in line for line in listed)
        assert any("/get_parameters" in line for line in ros2("service", "list", "-a", timeout=120).stdout.splitlines())
        typed = ros2("service", "type", "/state_estimator/stand_up", timeout=120)
        assert typed.stdout.strip() == "std_srvs/srv/Trigger"
        missing = ros2("service", "call", "/state_estimator/nope", "std_srvs/srv/Trigger", "--timeout", "2")
        assert missing.returncode == 1 and "not available" in missing.stderr
        bad = ros2("service", "call", "/state_estimator/damp", "std_srvs/srv/NoSuch")
        assert bad.returncode == 1 and "does not exist" in bad.stderr
    finally:
        node.stop()
    assert "service: e-stop: damping, latched until rearm" in node.log(), node.log()[-2000:]
