"""The Ray side of the experiments (go2_bringup.experiments.cluster), without a cluster:
domain ids unique per machine, filing a slot's result, the ``ray start`` command line.
The cluster itself runs in tests/closed_loop/test_ray_cluster.py."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys

import pytest

from go2_bringup.experiments import cluster as C
from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import runner


def test_domain_ids_are_unique_on_the_machine_and_freed_with_their_holder(tmp_path):
    first, fd1 = C.claim_domain_id(tmp_path, 120, 122)
    second, fd2 = C.claim_domain_id(tmp_path, 120, 122)
    assert (first, second) == (120, 121)
    # Another process (another Ray node of the same machine) gets the next one.
    code = ("import sys; from pathlib import Path; from go2_bringup.experiments import cluster as C; "
            f"print(C.claim_domain_id(Path({str(tmp_path)!r}), 120, 122)[0])")
    other = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert other.stdout.strip() == "122"
    with pytest.raises(C.ClusterError, match="every ROS domain id 120-121"):
        C.claim_domain_id(tmp_path, 120, 121)
    os.close(fd1)  # the holder exits: its id is free again
    again, fd3 = C.claim_domain_id(tmp_path, 120, 122)
    assert again == 120
    os.close(fd2), os.close(fd3)


def _spec(**kw) -> P.TrialSpec:
    base = P.chains_for("tracking", ["ours"], trials=1, seed=0)[0][0][0]
    return dataclasses.replace(base, **kw)


def test_a_slot_result_is_filed_like_a_local_run_with_the_heads_paths(tmp_path):
    params = tmp_path / "point" / "ccmpc_params.yaml"
    spec = _spec(ccmpc_params=str(params))
    scratch, local_params = "/tmp/go2-ray-trial-abc", "/tmp/go2-ray-trial-abc/ccmpc_params.yaml"
    local = dataclasses.replace(spec, ccmpc_params=local_params)
    tid = spec.trial_id
    result = {"record": {"trial_id": tid, "status": "ok", "spec": dataclasses.asdict(local),
                         "bag": f"{scratch}/bags/{tid}",
                         "command": ["bringup.py", "--ccmpc-params", local_params, "--summary",
                                     f"{scratch}/trials/{tid}.summary.json"]},
              "node_id": "ab" * 28, "host": "node2", "scratch": scratch, "params_path": local_params,
              "files": {f"series/{tid}.npz": b"npz", f"logs/{tid}.log": b"log",
                        f"bags/{tid}/trial00.mcap": b"mcap", f"bags/{tid}/metadata.yaml": b"meta"}}
    record = C.file_result(result, spec, tmp_path)
    paths = runner.TrialPaths.of(tmp_path, spec)
    assert paths.series.read_bytes() == b"npz" and paths.log.read_bytes() == b"log"
    assert sorted(p.name for p in paths.bag.iterdir()) == ["metadata.yaml", "trial00.mcap"]
    on_disk = json.loads(paths.record.read_text())
    assert on_disk == record
    assert runner.reusable(on_disk, spec)  # the head's spec: the next run reuses it
    assert record["bag"] == str(paths.bag)
    assert record["command"] == ["bringup.py", "--ccmpc-params", str(params), "--summary",
                                 f"{tmp_path}/trials/{tid}.summary.json"]
    assert record["ray_node_id"] == "ab" * 28 and record["ray_node"] == "node2"


def test_a_slot_result_with_a_path_outside_the_trial_folders_is_refused(tmp_path):
    spec = _spec()
    result = {"record": {"trial_id": spec.trial_id, "status": "ok"}, "node_id": "n", "host": "h",
              "scratch": "/s", "params_path": None, "files": {"../../etc/evil": b"x"}}
    for rel in ("../../etc/evil", "/etc/evil", "trials/other.json", "series/../../x"):
        result["files"] = {rel: b"x"}
        with pytest.raises(C.ClusterError, match="outside the trial folders"):
            C.file_result(result, spec, tmp_path / "out")
    assert not (tmp_path / "etc").exists() and not (tmp_path / "out").exists()


def _node_args(*argv):
    return C.node_parser().parse_args(list(argv))


def test_the_ray_start_command_of_a_head_and_of_a_worker():
    head = C.ray_start_command(_node_args("--head", "--slots", "3", "--node-ip-address", "127.0.0.1"), "ray")
    assert head[:2] == ["ray", "start"] and "--head" in head and "--include-dashboard=false" in head
    assert json.loads(head[head.index("--resources") + 1]) == {C.NODE_RESOURCE: 1, C.SLOT_RESOURCE: 3}
    assert head[head.index("--port") + 1] == "6379"
    assert head[head.index("--node-ip-address") + 1] == "127.0.0.1"
    worker = C.ray_start_command(_node_args("--address", "10.0.0.5:6379", "--num-cpus", "4", "--block"), "ray")
    assert worker[worker.index("--address") + 1] == "10.0.0.5:6379" and "--head" not in worker
    # Without --slots: one per CPUS_PER_TRIAL of the CPUs it offers.
    assert json.loads(worker[worker.index("--resources") + 1]) == {C.NODE_RESOURCE: 1,
                                                                   C.SLOT_RESOURCE: 4 // C.CPUS_PER_TRIAL}
    assert worker[-1] == "--block"
    assert C.ray_start_command(_node_args("--stop"), "ray") == ["ray", "stop"]
    with pytest.raises(SystemExit):
        _node_args("--head", "--address", "x:1")  # one role


def test_a_negative_slot_count_is_refused():
    with pytest.raises(C.ClusterError, match="--slots"):
        C.ray_start_command(_node_args("--head", "--slots", "-1"), "ray")


def test_the_revision_names_uncommitted_code_changes(tmp_path):
    assert C.repo_revision(tmp_path) is None  # no checkout
    git = ["git", "-C", str(tmp_path), "-c", "user.email=t@example.com", "-c", "user.name=t"]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    (tmp_path / "src").mkdir()
    (tmp_path / "src" / "a.py").write_text("x = 1\n")
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-q", "-m", "a"], check=True)
    head = subprocess.run([*git, "rev-parse", "HEAD"], capture_output=True, text=True, check=True).stdout.strip()
    assert C.repo_revision(tmp_path) == head
    (tmp_path / "notes.txt").write_text("not code")  # outside src/, scripts/, config/
    assert C.repo_revision(tmp_path) == head
    (tmp_path / "src" / "a.py").write_text("x = 2\n")
    assert C.repo_revision(tmp_path).startswith(head + "+")
