"""The trial scheduler (go2_bringup.experiments.runner.run_chains).

The trial function here stands in for ``bringup.py`` so that the scheduling rules
(stages in order, a chain stops at a failed stage, finished trials are reused,
errors are rerun, jobs get distinct slots) are checked exactly; the real runs are
checked end to end by tests/closed_loop/test_experiments_reduced.py.
"""

from __future__ import annotations

import dataclasses
import json
import threading

from go2_bringup.experiments import protocols as P
from go2_bringup.experiments import runner


def _fake_trials(fail_from_kg: float):
    calls, slots, lock = [], set(), threading.Lock()

    def trial_fn(spec, out, slot):
        with lock:
            calls.append(spec.trial_id)
            slots.add(slot)
        fell = spec.level >= fail_from_kg
        return {"trial_id": spec.trial_id, "status": "ok", "fell": fell,
                "progress_m": 0.0 if fell else 10.0, "heading_drift_deg": 0.0}

    return trial_fn, calls, slots


def test_a_chain_stops_after_the_first_failed_stage(tmp_path):
    chains = P.chains_for("payload", ["ours", "baseline"], trials=2, seed=0)
    trial_fn, calls, slots = _fake_trials(fail_from_kg=7.5)
    skipped = []
    records = runner.run_chains(chains, tmp_path, jobs=3, trial_fn=trial_fn, on_skip_levels=skipped.append)
    # 2.5, 5 and 7.5 kg run (7.5 fails: both trials fell), 10 kg and up never run.
    assert sorted(calls) == sorted(f"payload/{c}/payload_{kg:g}/trial{k:02d}"
                                   for c in ("ours", "baseline") for kg in (2.5, 5.0, 7.5) for k in (0, 1))
    assert len(records) == 12
    assert skipped == [2 * (len(P.PAYLOADS_KG) - 3)] * 2
    assert slots <= {0, 1, 2}


def _write_record(out, spec, status, spec_dict=None):
    path = runner.TrialPaths.of(out, spec).record
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"trial_id": spec.trial_id, "status": status, "fell": False,
                                "spec": spec_dict or dataclasses.asdict(spec)}))


def test_finished_trials_are_reused_and_errors_rerun(tmp_path):
    chain = P.chains_for("tracking", ["ours"], trials=2, seed=0)
    done, errored = chain[0][0][0], chain[1][0][0]
    for spec, status in ((done, "ok"), (errored, "error")):
        _write_record(tmp_path, spec, status)
    calls, seen = [], []

    def trial_fn(spec, out, slot):
        calls.append(spec.trial_id)
        return {"trial_id": spec.trial_id, "status": "ok", "fell": False}

    runner.run_chains(chain, tmp_path, jobs=1, trial_fn=trial_fn,
                      on_done=lambda spec, rec, reused: seen.append((spec.trial_id, reused)))
    assert calls == [errored.trial_id]
    assert sorted(seen) == sorted([(done.trial_id, True), (errored.trial_id, False)])


def test_a_record_of_another_spec_is_stale_and_rerun(tmp_path):
    spec = P.chains_for("tracking", ["ours"], trials=1, seed=0)[0][0][0]
    # Written before sensor noise was part of the spec: same trial id, other run.
    old = {k: v for k, v in dataclasses.asdict(spec).items() if k != "sensor_noise"}
    _write_record(tmp_path, spec, "ok", spec_dict=old)
    assert not runner.reusable(runner.load_record(runner.TrialPaths.of(tmp_path, spec).record), spec)
    calls = []
    runner.run_chains([[[spec]]], tmp_path, jobs=1,
                      trial_fn=lambda s, out, slot: calls.append(s.trial_id) or {"status": "ok", "fell": False})
    assert calls == [spec.trial_id]
    _write_record(tmp_path, spec, "ok")
    assert runner.reusable(runner.load_record(runner.TrialPaths.of(tmp_path, spec).record), spec)


def test_an_exception_in_a_trial_is_recorded_as_an_error(tmp_path):
    chain = P.chains_for("tracking", ["ours"], trials=1, seed=0)

    def broken(spec, out, slot):
        raise RuntimeError("simulated crash")

    (rec,) = runner.run_chains(chain, tmp_path, trial_fn=broken)
    assert rec["status"] == "error" and "simulated crash" in rec["error"]
    on_disk = json.loads(runner.TrialPaths.of(tmp_path, chain[0][0][0]).record.read_text())
    assert on_disk["status"] == "error"


def test_a_disturbed_lockstep_run_is_not_a_result():
    clean = {"mode": "lockstep", "bridge": {"lockstep_timeouts": 0, "stale_commands_dropped": 0}}
    assert runner.disturbance(clean) is None
    crossed = {"mode": "lockstep", "bridge": {"lockstep_timeouts": 1, "stale_commands_dropped": 3012}}
    assert "3012 stale" in runner.disturbance(crossed)
    # Realtime runs drop stale commands by design.
    assert runner.disturbance({"mode": "realtime", "bridge": {"stale_commands_dropped": 5}}) is None


def test_a_child_dies_with_its_parent(tmp_path):
    """PARENT_DEATH_SIGNAL: a grandchild started with it is gone once its parent is killed."""
    import os
    import signal
    import subprocess
    import sys
    import time

    from go2_bringup.launcher import PARENT_DEATH_SIGNAL

    assert PARENT_DEATH_SIGNAL is not None  # Linux
    pid_file = tmp_path / "child.pid"
    parent_code = (
        "import subprocess, sys, time\n"
        "from go2_bringup.launcher import PARENT_DEATH_SIGNAL\n"
        "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)'],"
        " preexec_fn=PARENT_DEATH_SIGNAL, start_new_session=True)\n"
        f"open({str(pid_file)!r}, 'w').write(str(c.pid))\n"
        "time.sleep(60)\n")
    parent = subprocess.Popen([sys.executable, "-c", parent_code], env=dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path)))
    deadline = time.monotonic() + 20
    while not pid_file.exists() or not pid_file.read_text():
        assert time.monotonic() < deadline
        time.sleep(0.05)
    child = int(pid_file.read_text())
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.monotonic() + 10
    while True:
        try:
            os.kill(child, 0)
        except ProcessLookupError:
            break
        # A zombie counts as gone (its parent, the test runner's init, reaps it).
        if open(f"/proc/{child}/stat").read().split(")")[1].split()[0] == "Z":
            break
        assert time.monotonic() < deadline, "the grandchild outlived its parent"
        time.sleep(0.05)


def test_a_lost_slot_hands_its_trial_to_another_and_is_not_used_again(tmp_path):
    chains = P.chains_for("tracking", ["ours", "baseline"], trials=3, seed=0)
    ran, lost, lock = [], [], threading.Lock()

    def trial_fn(spec, out, slot):
        if slot == 0:  # its node died under it
            raise runner.SlotLost("node gone")
        with lock:
            ran.append((spec.trial_id, slot))
        return {"trial_id": spec.trial_id, "status": "ok", "fell": False}

    records = runner.run_chains(chains, tmp_path, jobs=3, trial_fn=trial_fn,
                                on_slot_lost=lambda slot, spec, exc: lost.append(slot))
    assert sorted(r["trial_id"] for r in records) == sorted(
        f"tracking/{c}/flat/trial{k:02d}" for c in ("ours", "baseline") for k in range(3))
    assert all(r["status"] == "ok" for r in records)
    assert lost == [0] and {slot for _, slot in ran} <= {1, 2}


def test_trials_left_when_every_slot_is_lost_are_errors_to_rerun(tmp_path):
    chains = P.chains_for("tracking", ["ours"], trials=2, seed=0)

    def trial_fn(spec, out, slot):
        raise runner.SlotLost("node gone")

    records = runner.run_chains(chains, tmp_path, jobs=2, trial_fn=trial_fn)
    assert len(records) == 2
    assert all(r["status"] == "error" and "NoSlotsLeft" in r["error"] for r in records)
    # Filed as errors, so that the next run reruns them.
    for spec in (c[0][0] for c in chains):
        assert not runner.reusable(runner.load_record(runner.TrialPaths.of(tmp_path, spec).record), spec)
