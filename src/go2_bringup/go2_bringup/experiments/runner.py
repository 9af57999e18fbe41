"""Run experiment trials through ``scripts/bringup.py``, in parallel, resumable.

Layout under ``--out`` (default ``results/``), per trial id
``<experiment>/<controller>/<condition>/trialNN``:

* ``trials/<id>.json``  the spec, ``status`` (``ok``: the run finished and its
  metrics are in the record -- the robot may have fallen, that is a result;
  ``error``: the run itself failed, with the exit code and the log tail) and
  the metrics of ``analysis.trial_metrics``;
* ``series/<id>.npz``   the arrays the plots need, read from the bag once;
* ``bags/<id>/``        the trial's rosbag2 (mcap), every topic;
* ``logs/<id>.log``     the bringup output.

A rerun skips trials whose record has ``status: ok`` and the same spec, and reruns
``error`` ones and those whose spec changed.
Each parallel job gets its own ``ROS_DOMAIN_ID`` (``DOMAIN_ID_BASE`` + job slot)
so that runs side by side never see each other's topics.
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import json
import os
import queue
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

from go2_bringup.experiments import analysis
from go2_bringup.launcher import PARENT_DEATH_SIGNAL
from go2_bringup.experiments import protocols as P
from go2_common import names

#: Domain id of job slot 0; slots count up from here (ids 0-232 are valid for Fast DDS).
#: Two ``run_experiments.py`` at once need different bases (``--domain-base``).
DOMAIN_ID_BASE = 60
#: Topics recorded in each trial's bag: what the analysis and plots read, plus the
#: command, the controller's state changes and the diagnostics.  Recording every
#: topic (``bringup.py --record`` alone) makes the recorder the busiest process of
#: a run (/clock, /lowcmd and /state_estimate at 500 Hz); rerun a trial with
#: ``bringup.py --record`` (its command is in the trial record) to get them all.
#: Relative names are in the stack's namespace (bringup resolves them).
RECORDED_TOPICS = (names.GROUND_TRUTH, names.MPC_OUTPUT, names.LOWSTATE, names.POLICY_ACTION,
                   names.CMD_VEL, names.CONTROLLER_STATUS, names.DIAGNOSTICS, names.ODOM)
#: Wall-time limit of one trial: this much per simulated second, plus start-up.
TIMEOUT_PER_SIM_S = 8.0
TIMEOUT_STARTUP_S = 180.0


@dataclasses.dataclass
class TrialPaths:
    record: Path
    series: Path
    bag: Path
    log: Path

    @classmethod
    def of(cls, out: Path, spec: P.TrialSpec) -> "TrialPaths":
        tid = spec.trial_id
        return cls(record=out / "trials" / f"{tid}.json", series=out / "series" / f"{tid}.npz",
                   bag=out / "bags" / tid, log=out / "logs" / f"{tid}.log")


def load_record(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def write_record(path: Path, data: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)  # atomic: a record is either complete or absent


def disturbance(summary: dict) -> str | None:
    """Why a lockstep run cannot be trusted, or None.

    In lockstep every tick is answered exactly once, so a lockstep timeout (no answer
    within seconds) or stale commands at the bridge (answers to ticks already stepped)
    mean something else was publishing on the same topics -- another stack on the same
    ROS_DOMAIN_ID -- or a node stalled.  Such a trial is recorded as an error (rerun
    next time), never as a result."""
    if summary.get("mode") != "lockstep":
        return None
    bridge = summary.get("bridge") or {}
    timeouts = int(bridge.get("lockstep_timeouts", 0) or 0)
    stale = int(bridge.get("stale_commands_dropped", 0) or 0)
    if timeouts or stale:
        return (f"lockstep run disturbed: {timeouts} lockstep timeout(s), {stale} stale command(s) "
                "at the bridge (another stack on the same ROS_DOMAIN_ID, or a stalled node)")
    return None


def run_trial(spec: P.TrialSpec, out: Path, slot: int, *, bringup: Path, record_bag: bool = True,
              domain_base: int = DOMAIN_ID_BASE, sched: str | None = None) -> dict:
    """Run one trial (blocking) and write its record; returns the record.  ``sched``:
    bringup's ``--sched`` (None: its default); lockstep results do not depend on it."""
    paths = TrialPaths.of(out, spec)
    for p in (paths.record, paths.series, paths.log):
        p.parent.mkdir(parents=True, exist_ok=True)
    if paths.bag.exists():
        shutil.rmtree(paths.bag)  # a partial bag of an earlier, interrupted attempt
    paths.bag.parent.mkdir(parents=True, exist_ok=True)
    summary_path = paths.record.with_suffix(".summary.json")
    summary_path.unlink(missing_ok=True)
    cmd = [sys.executable, str(bringup), *spec.bringup_args(), "--summary", str(summary_path)]
    if sched is not None:
        cmd += ["--sched", sched]
    if record_bag:
        cmd += ["--record", str(paths.bag), "--record-topics", ",".join(RECORDED_TOPICS)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_base + slot), PYTHONUNBUFFERED="1")
    timeout = TIMEOUT_STARTUP_S + TIMEOUT_PER_SIM_S * spec.duration_s
    record = {"trial_id": spec.trial_id, "spec": dataclasses.asdict(spec), "command": cmd[1:]}
    started = time.monotonic()
    with open(paths.log, "w") as log:
        try:
            # The bringup dies with this process (no orphan stack left on the domain).
            proc = subprocess.run(cmd, stdout=log, stderr=subprocess.STDOUT, env=env,
                                  timeout=timeout, check=False, preexec_fn=PARENT_DEATH_SIGNAL)
            code = proc.returncode
        except subprocess.TimeoutExpired:
            code = None
    record["wall_total_s"] = round(time.monotonic() - started, 1)
    summary = load_record(summary_path)
    disturbed = disturbance(summary) if summary else None
    if code != 0 or summary is None or disturbed:
        tail = paths.log.read_text(errors="replace")[-3000:] if paths.log.exists() else ""
        why = "timed out" if code is None else f"exit code {code}"
        record.update(status="error", log_tail=tail,
                      error=disturbed or (f"bringup {why}" + ("" if summary else ", no summary")))
        if summary:
            record["summary"] = {"bridge": summary.get("bridge")}
        write_record(paths.record, record)
        return record
    series = None
    if record_bag:
        try:
            series = analysis.load_trial_series(paths.bag)
            series.save(paths.series)
        except Exception as exc:  # noqa: BLE001 - a broken bag is reported, the run still counts
            record["bag_error"] = f"{type(exc).__name__}: {exc}"
    record.update(status="ok", bag=str(paths.bag) if record_bag else None,
                  **analysis.trial_metrics(spec, summary, series))
    record["summary"] = {k: summary.get(k) for k in ("mpc_cycle_ms_p50", "mpc_cycle_ms_p99",
                                                     "mpc_rate_hz", "policy_rate_hz", "llc_rate_hz",
                                                     "cpu_s", "bridge")}
    write_record(paths.record, record)
    summary_path.unlink(missing_ok=True)
    return record


def reusable(record: dict | None, spec: P.TrialSpec) -> bool:
    """Whether a record on disk is a finished run of exactly ``spec``.

    A record of another spec under the same trial id (e.g. from before a protocol
    change such as turning sensor noise on) is stale: the trial is run again."""
    if not record or record.get("status") != "ok":
        return False
    return record.get("spec") == spec.to_dict()


class SlotLost(RuntimeError):
    """A trial slot is gone (its cluster node died): the trial it ran is run on another slot,
    and the slot is not used again."""


class NoSlotsLeft(RuntimeError):
    """Every trial slot was lost."""


@dataclasses.dataclass
class ChainState:
    chain: P.Chain
    stage: int = 0
    results: dict = dataclasses.field(default_factory=dict)  # trial_id -> record
    stopped: bool = False

    def current(self) -> P.Stage:
        return self.chain[self.stage]

    def trials_left_after_current(self) -> int:
        return sum(len(s) for s in self.chain[self.stage + 1:])


def run_chains(chains: list[P.Chain], out: Path, *, jobs: int = 1,
               trial_fn: Callable[[P.TrialSpec, Path, int], dict],
               on_done: Callable[[P.TrialSpec, dict, bool], None] | None = None,
               on_skip_levels: Callable[[int], None] | None = None,
               on_slot_lost: Callable[[int, P.TrialSpec, SlotLost], None] | None = None) -> list[dict]:
    """Run every chain's stages in order with up to ``jobs`` trials at once.

    ``trial_fn(spec, out, slot)`` runs one trial on slot ``0 <= slot < jobs`` and returns
    its record; records already on disk with ``status: ok`` and the same spec are reused
    (``on_done(spec, rec, True)``).  A chain stops after a stage that did not pass
    (``protocols.stage_passed``); ``on_skip_levels(n)`` is told how many trials that left
    unrun.  A ``trial_fn`` that raises ``SlotLost`` loses that slot for good
    (``on_slot_lost(slot, spec, exc)``) and its trial goes to the next free slot; when
    every slot is lost, the trials still waiting are recorded as errors (``NoSlotsLeft``)."""
    states = [ChainState(c) for c in chains if c]
    records: list[dict] = []
    jobs = max(1, jobs)
    slots: queue.Queue[int] = queue.Queue()
    for s in range(jobs):
        slots.put(s)
    lost: set[int] = set()

    def with_slot(spec: P.TrialSpec) -> dict:
        while True:
            try:
                slot = slots.get(timeout=0.5)
            except queue.Empty:
                if len(lost) == jobs:
                    raise NoSlotsLeft(f"all {jobs} trial slots were lost") from None
                continue
            try:
                return trial_fn(spec, out, slot)
            except SlotLost as exc:
                lost.add(slot)
                if on_slot_lost:
                    on_slot_lost(slot, spec, exc)
            finally:
                if slot not in lost:
                    slots.put(slot)

    with cf.ThreadPoolExecutor(max_workers=jobs) as pool:
        running: dict[cf.Future, tuple[ChainState, P.TrialSpec]] = {}

        def submit_stage(state: ChainState) -> None:
            while not state.stopped:
                todo = []
                for spec in state.current():
                    existing = load_record(TrialPaths.of(out, spec).record)
                    if reusable(existing, spec):
                        state.results[spec.trial_id] = existing
                        records.append(existing)
                        if on_done:
                            on_done(spec, existing, True)
                    else:
                        todo.append(spec)
                if todo:
                    for spec in todo:
                        running[pool.submit(with_slot, spec)] = (state, spec)
                    return
                _advance(state)  # the whole stage was on disk already

        def _advance(state: ChainState) -> None:
            stage = state.current()
            passed = P.stage_passed([(s, state.results[s.trial_id]) for s in stage])
            if passed and state.stage + 1 < len(state.chain):
                state.stage += 1
            else:
                if on_skip_levels:
                    on_skip_levels(state.trials_left_after_current())
                state.stopped = True

        for state in states:
            submit_stage(state)
        while running:
            done, _ = cf.wait(list(running), return_when=cf.FIRST_COMPLETED)
            for fut in done:
                state, spec = running.pop(fut)
                try:
                    rec = fut.result()
                except Exception as exc:  # noqa: BLE001 - recorded, the others go on
                    rec = {"trial_id": spec.trial_id, "spec": dataclasses.asdict(spec),
                           "status": "error", "error": f"{type(exc).__name__}: {exc}"}
                    write_record(TrialPaths.of(out, spec).record, rec)
                state.results[spec.trial_id] = rec
                records.append(rec)
                if on_done:
                    on_done(spec, rec, False)
                if all(s.trial_id in state.results for s in state.current()):
                    _advance(state)
                    submit_stage(state)
    return records
