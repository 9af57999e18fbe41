"""Experiments on a two-node Ray cluster on this machine: ``run_experiments.py --ray``.

A head and a worker node (``scripts/ray_node.py``, one trial slot each) on 127.0.0.1
run the reduced protocols through the full ROS stack.  Checked: the records come
back to the head's ``--out`` from both nodes, with the bag and the series; the
tables and REPORT.md are written; a worker killed in the middle of a run loses no
finished trial, its trial goes to the other node, and the same command then only
reuses what is on disk.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]
NODE_SCRIPT = REPO_ROOT / "scripts" / "ray_node.py"
EXPERIMENTS = REPO_ROOT / "scripts" / "run_experiments.py"
#: Per node: one CPU and one trial slot, a small object store (a trial's files are ~10 MB).
NODE_ARGS = ("--node-ip-address", "127.0.0.1", "--num-cpus", "1", "--slots", "1",
             "--object-store-memory", str(200 * 1024 * 1024), "--block")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _alive_nodes(address: str) -> list[dict]:
    code = ("import json, os, ray; os.environ.setdefault('RAY_AUTH_MODE', 'token'); "
            f"ray.init(address={address!r}, logging_level='ERROR', log_to_driver=False); "
            "print(json.dumps([{'id': n['NodeID'], 'head': 'node:__internal_head__' in n['Resources']} "
            "for n in ray.nodes() if n['Alive']]))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False,
                         env=dict(os.environ, RAY_AUTH_MODE="token"))
    return json.loads(run.stdout.strip().splitlines()[-1]) if run.returncode == 0 and run.stdout.strip() else []


def _start_node(log: Path, *role: str) -> subprocess.Popen:
    # Its own session: killing the group kills this node alone (raylet, workers, trials).
    return subprocess.Popen([sys.executable, str(NODE_SCRIPT), *role, *NODE_ARGS], stdout=open(log, "w"),
                            stderr=subprocess.STDOUT, start_new_session=True)


def _kill(proc: subprocess.Popen, sig=signal.SIGKILL) -> None:
    try:
        os.killpg(proc.pid, sig)
    except ProcessLookupError:
        pass
    proc.wait(timeout=60)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    logs = tmp_path_factory.mktemp("ray_nodes")
    port = _free_port()
    address = f"127.0.0.1:{port}"
    head = _start_node(logs / "head.log", "--head", "--port", str(port))
    worker = None
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and len(_alive_nodes(address)) < 1:
            assert head.poll() is None, (logs / "head.log").read_text()[-3000:]
            time.sleep(2)
        worker = _start_node(logs / "worker.log", "--address", address)
        nodes = []
        while time.monotonic() < deadline and len(nodes) < 2:
            assert worker.poll() is None, (logs / "worker.log").read_text()[-3000:]
            time.sleep(2)
            nodes = _alive_nodes(address)
        assert len(nodes) == 2, (logs / "worker.log").read_text()[-3000:]
        yield {"address": address, "worker": worker, "logs": logs,
               "worker_id": next(n["id"] for n in nodes if not n["head"]),
               "head_id": next(n["id"] for n in nodes if n["head"])}
    finally:
        for proc in (worker, head):
            if proc is not None:
                _kill(proc, signal.SIGTERM)


def _experiments(out: Path, address: str, *args: str, timeout: float = 900.0) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, str(EXPERIMENTS), "--ray", address, "--reduced", "--controllers",
                             "ours", "--out", str(out), *args], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def _records(out: Path) -> dict[str, dict]:
    return {p.relative_to(out / "trials").as_posix(): json.loads(p.read_text())
            for p in sorted((out / "trials").glob("**/trial*.json")) if not p.name.endswith(".summary.json")}


@pytest.fixture(scope="module")
def reduced_on_two_nodes(cluster, tmp_path_factory):
    out = tmp_path_factory.mktemp("ray_reduced")
    proc = _experiments(out, cluster["address"], "--trials", "1")
    output, _ = proc.communicate(timeout=1200)
    assert proc.returncode == 0, output[-5000:]
    return out, output


def test_the_reduced_protocols_run_on_both_nodes_and_come_back_to_the_head(cluster, reduced_on_two_nodes):
    out, output = reduced_on_two_nodes
    records = _records(out)
    assert len(records) == 6  # tracking, push, 2 terrain, payload, biased payload
    assert all(r["status"] == "ok" for r in records.values()), records
    assert {r["ray_node_id"] for r in records.values()} == {cluster["head_id"], cluster["worker_id"]}
    assert "2 trial slot(s) on 2 node(s)" in output
    for r in records.values():
        # Each trial had its own ROS domain on its node, and lockstep saw no foreign stack.
        assert r["summary"]["bridge"]["lockstep_timeouts"] == 0
        assert str(out) in r["bag"] and Path(r["bag"]).is_dir()
        assert not any("go2-ray-trial-" in a for a in r["command"])  # the head's paths, not the scratch
    from go2_bringup.experiments.runner import TrialPaths
    from go2_bringup.experiments import protocols as P
    from go2_tools.bag_reader import BagReader

    for r in records.values():
        paths = TrialPaths.of(out, P.TrialSpec.from_dict(r["spec"]))
        assert paths.series.is_file() and paths.log.is_file()
        with BagReader(paths.bag) as bag:
            assert bag.complete, bag.problems
    for experiment in P.EXPERIMENTS:
        csv = (out / experiment / "trials.csv").read_text().splitlines()
        assert "ray_node_id" in csv[0].split(",") and len(csv) > 1
        assert (out / experiment / "table.md").is_file()
    assert (out / "REPORT.md").is_file()


def test_a_sweep_runs_its_points_on_the_cluster_with_their_parameters(cluster, tmp_path):
    out = tmp_path / "sweep"
    proc = _experiments(out, cluster["address"], "--experiment", "tracking", "--trials", "1", "--no-bags",
                        "--sweep", "ccmpc.mpc.friction_coefficient=0.1,0.6")
    output, _ = proc.communicate(timeout=900)
    assert proc.returncode == 0, output[-4000:]
    by_point = {}
    for mu in ("0.1", "0.6"):
        folder = out / f"mpc.friction_coefficient={mu}"
        (record,) = _records(folder).values()
        assert record["status"] == "ok"
        assert record["spec"]["ccmpc_params"] == str(folder / "ccmpc_params.yaml")
        by_point[mu] = record
    # The same seed and trial: only the parameter differs, and it reached the node's CCMPC.
    assert by_point["0.1"]["rmse_vx"] != by_point["0.6"]["rmse_vx"]
    table = (out / "SWEEP.md").read_text()
    assert "mpc.friction_coefficient = 0.1 | Ours" in table and "mpc.friction_coefficient = 0.6 | Ours" in table
    assert (out / "sweep_tracking.png").is_file()


def test_a_worker_killed_mid_run_loses_no_finished_trial(cluster, tmp_path):
    out = tmp_path / "kill"
    proc = _experiments(out, cluster["address"], "--experiment", "tracking", "--trials", "4", "--no-bags")
    try:
        # Wait for the worker's first finished trial, then kill the worker node.
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            done = _records(out)
            if any(r.get("ray_node_id") == cluster["worker_id"] for r in done.values()):
                break
            assert proc.poll() is None, proc.stdout.read()[-4000:]
            time.sleep(1)
        before = _records(out)
        _kill(cluster["worker"])
        output, _ = proc.communicate(timeout=900)
    finally:
        if proc.poll() is None:
            proc.kill()
    after = _records(out)
    for trial_id, record in before.items():
        assert after[trial_id] == record  # filed by the head, never run again
    assert proc.returncode == 0, output[-4000:]
    assert len(after) == 4 and all(r["status"] == "ok" for r in after.values())
    # The rest ran on the head's slot; a trial in flight on the worker, if any, moved there.
    assert {r["ray_node_id"] for r in after.values() if r not in before.values()} <= {cluster["head_id"]}
    rerun = _experiments(out, cluster["address"], "--experiment", "tracking", "--trials", "4", "--no-bags")
    output, _ = rerun.communicate(timeout=600)
    assert rerun.returncode == 0, output[-4000:]
    assert "'reused': 4" in output and _records(out) == after
