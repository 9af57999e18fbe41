"""Helpers for node tests: start real node processes, talk to them over real DDS.

Every node test runs the node under test as a separate process (the installed
``ros2_ws`` entry point, as ``ros2 run`` would) and a test-side rclpy node in the
pytest process.  ``ROS_DOMAIN_ID`` is set per test run by scripts/test.py.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]


def executable(package: str, name: str) -> str:
    """Path of an installed node executable (``<prefix>/lib/<package>/<name>``)."""
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        candidate = Path(prefix) / "lib" / package / name
        if candidate.exists():
            return str(candidate)
    found = shutil.which(name)
    if found:
        return found
    raise FileNotFoundError(f"{package}/{name} not installed (run scripts/test.py to build ros2_ws)")


class NodeProcess:
    """A node executable run as a child process with ``-p name:=value`` parameters."""

    def __init__(self, package: str, name: str, params: dict | None = None,
                 log_path: Path | None = None, env: dict | None = None) -> None:
        args = [executable(package, name), "--ros-args"]
        for key, value in (params or {}).items():
            if isinstance(value, bool):
                value = "true" if value else "false"
            args += ["-p", f"{key}:={value}"]
        self.log_path = log_path
        self._log = open(log_path, "w") if log_path else subprocess.DEVNULL
        self.proc = subprocess.Popen(args, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True,
                                     env=None if env is None else {**os.environ, **env})

    def stop(self, timeout: float = 10.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        if self.log_path:
            self._log.close()
        return self.proc.returncode

    def log(self) -> str:
        return self.log_path.read_text() if self.log_path and self.log_path.exists() else ""


def end_helper(proc: subprocess.Popen, timeout: float = 10.0, sig: int | None = signal.SIGTERM) -> int:
    """Stop a test's helper process (a publisher, an echo): ``sig`` (None: it is ending on
    its own, e.g. its stdin was closed), then SIGKILL if it is still there after ``timeout``
    s; its exit code.  Why the kill: Fast DDS 2.14 can deadlock tearing a participant down
    (seen with gdb: destroying an entity while a participant that just left is removed), and
    a helper hung in its exit is not what a test checks."""
    if sig is not None and proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


def spin_until(node, predicate, timeout: float, executor=None) -> bool:
    """Spin ``node`` (a TickNode or Node) until ``predicate()`` or ``timeout`` seconds."""
    import rclpy  # noqa: PLC0415

    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return True
        if hasattr(node, "spin_ticks"):
            node.spin_ticks(0.02, executor)
            if executor is not None:
                node.spin_others(executor, period_s=0.0)
        else:
            rclpy.spin_once(node, timeout_sec=0.02)
    return predicate()


def set_parameters(node, executor, remote: str, **values) -> list:
    """Set parameters of node ``remote`` (e.g. "/ccmpc") through its parameter services, as
    ``ros2 param set`` does; ``a__b=1`` sets ``a.b``. The SetParametersResults."""
    from rclpy.parameter import Parameter  # noqa: PLC0415
    from rclpy.parameter_client import AsyncParameterClient  # noqa: PLC0415

    params = AsyncParameterClient(node, remote)
    assert params.wait_for_services(timeout_sec=30.0), f"no parameter services of {remote}"
    future = params.set_parameters([Parameter(name.replace("__", "."), value=v) for name, v in values.items()])
    executor.spin_until_future_complete(future, timeout_sec=30.0)
    return future.result().results


class FoxgloveListener:
    """A Foxglove WebSocket client in a thread (the protocol of foxglove-sdk's server):
    it connects to ``ws://127.0.0.1:port`` (retrying until ``timeout``), subscribes to
    ``topics`` as they are advertised, and keeps each one's channel (topic -> advertised
    channel dict) and first message payload (topic -> CDR bytes)."""

    MESSAGE_DATA = 0x01  # binary opcode: message data (uint32 subscription id, uint64 time, payload)

    def __init__(self, port: int, topics, timeout: float = 120.0) -> None:
        import threading

        self.port, self.topics, self.timeout = port, tuple(topics), timeout
        self.channels: dict[str, dict] = {}
        self.received: dict[str, bytes] = {}
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> "FoxgloveListener":
        self._thread.start()
        return self

    def join(self, timeout: float | None = None) -> None:
        self._thread.join(timeout)

    @property
    def done(self) -> bool:
        return set(self.received) >= set(self.topics)

    def _run(self) -> None:
        import json
        import struct

        from websockets.sync.client import connect

        deadline = time.monotonic() + self.timeout
        try:
            while True:
                try:
                    ws = connect(f"ws://127.0.0.1:{self.port}", subprotocols=["foxglove.sdk.v1"], open_timeout=2.0)
                    break
                except OSError:
                    if time.monotonic() > deadline:
                        raise
                    time.sleep(0.2)
            subscribed: dict[str, int] = {}
            advertised_at: dict[str, float] = {}
            with ws:
                while not self.done and time.monotonic() < deadline:
                    # Subscribe 0.3 s after a channel's advertisement: foxglove-sdk 0.30 can
                    # answer "unknown channel" to a subscription that follows at once.
                    due = [t for t in self.topics if t in advertised_at and t not in subscribed
                           and time.monotonic() - advertised_at[t] > 0.3]
                    for topic in due:
                        subscribed[topic] = len(subscribed) + 1
                    if due:
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                            {"id": subscribed[t], "channelId": self.channels[t]["id"]} for t in due]}))
                    try:
                        frame = ws.recv(timeout=0.1)
                    except TimeoutError:
                        continue
                    if isinstance(frame, str):
                        msg = json.loads(frame)
                        if msg.get("op") == "advertise":
                            for ch in msg["channels"]:
                                self.channels[ch["topic"]] = ch
                                advertised_at.setdefault(ch["topic"], time.monotonic())
                    elif frame[0] == self.MESSAGE_DATA:
                        sub_id, _stamp = struct.unpack_from("<IQ", frame, 1)
                        topic = next(t for t, i in subscribed.items() if i == sub_id)
                        self.received.setdefault(topic, bytes(frame[13:]))
        except BaseException as exc:  # noqa: BLE001 - reported by the test
            self.error = exc


def free_port() -> int:
    """A TCP port that is free on 127.0.0.1 now."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def require_realtime_speed() -> float:
    """Skip a realtime closed-loop test while the machine is too slow for the realtime
    stack (go2_common.realtime: the speed probe above SPEED_PROBE_REALTIME_LIMIT_MS, more
    than ~2x the development VM's usual speed; a shared VM has such phases, docs/realtime.md).
    The probe's reading, ms, otherwise."""
    import pytest  # noqa: PLC0415

    from go2_common.realtime import SPEED_PROBE_REALTIME_LIMIT_MS, speed_probe_ms  # noqa: PLC0415

    probe = speed_probe_ms()
    if probe > SPEED_PROBE_REALTIME_LIMIT_MS:
        pytest.skip(f"machine too slow for the realtime stack now: speed probe {probe:.2f} ms > "
                    f"{SPEED_PROBE_REALTIME_LIMIT_MS} ms (usual 1.35 ms; docs/realtime.md)")
    return probe
