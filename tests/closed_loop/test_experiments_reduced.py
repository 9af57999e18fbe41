"""The experiment pipeline end to end: ``run_experiments.py --reduced`` on the real stack.

One short trial of each protocol (one level, a few seconds) with the committed
``ours`` policy through the full ROS stack; checks that every trial produced a
record, a readable bag and its series, that the tables, plots and REPORT.md are
written, and that a rerun reuses the finished trials instead of running them again.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]
SCRIPT = REPO_ROOT / "scripts" / "run_experiments.py"


#: Its own ROS domain, so that a stack running beside the tests cannot disturb it.
DOMAIN_BASE = 150 + os.getpid() % 80


def _run(out: Path, *args: str, timeout: float = 900.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, str(SCRIPT), "--reduced", "--controllers", "ours",
                           "--trials", "1", "--out", str(out), "--domain-base", str(DOMAIN_BASE),
                           *args],
                          capture_output=True, text=True, timeout=timeout, check=False)


@pytest.fixture(scope="module")
def reduced_results(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("experiments")
    run = _run(out, "--experiment", "all")
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    return out


def _records(out: Path) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((out / "trials").glob("**/trial*.json"))]


def test_every_protocol_ran_its_trials_through_the_stack(reduced_results):
    records = _records(reduced_results)
    by_exp = {}
    for r in records:
        by_exp.setdefault(r["spec"]["experiment"], []).append(r)
    assert {e: len(v) for e, v in by_exp.items()} == {
        "tracking": 1, "push": 1, "terrain": 2, "payload": 1, "biased_payload": 1}
    for r in records:
        assert r["status"] == "ok", r
        assert r["summary"]["bridge"]["lockstep_timeouts"] == 0
        # 500 Hz MPC and LLC in sim time, policy at 50 Hz.
        assert r["summary"]["mpc_rate_hz"] == pytest.approx(500.0, rel=0.03)
        assert r["summary"]["policy_rate_hz"] == pytest.approx(50.0, rel=0.05)
        # The safety machine enters LOCOMOTION at 2.5 s of sim time; the monitor stamps the
        # status message with its newest ground-truth sample (100 Hz, and it may lag).
        assert 2.5 <= r["locomotion_start_s"] <= 2.8
        assert isinstance(r["rmse_vx"], float)
    push = by_exp["push"][0]
    # The reduced push protocol is one 10 N level; the stack holds it (the paper's Ours: 105 N).
    assert push["fell"] is False and push["max_force_n"] == 10.0
    payload = by_exp["payload"][0]
    assert payload["calf_tau_ff_mean_nm"] > 0.0


def test_bags_and_series_are_complete(reduced_results):
    from go2_bringup.experiments.analysis import TrialSeries
    from go2_tools.bag_reader import BagReader

    for r in _records(reduced_results):
        with BagReader(r["bag"]) as bag:
            assert bag.complete, bag.problems
            assert bag.topics["/go2/lowstate"].count > 1000
            assert "/go2/policy/action" in bag.topics and "/go2/sim/ground_truth" in bag.topics
        series = TrialSeries.load(reduced_results / "series" / f"{r['trial_id']}.npz")
        # Ground truth at 100 Hz over the whole run (the bag starts with the stack).
        assert series.truth_t.size >= 0.9 * 100 * r["spec"]["duration_s"]
        assert series.action.shape[1] == 12


def test_tables_plots_and_report_are_written(reduced_results):
    for exp in ("tracking", "push", "terrain", "payload", "biased_payload"):
        assert (reduced_results / exp / "trials.csv").exists()
        assert "Ours" in (reduced_results / exp / "table.md").read_text()
    assert (reduced_results / "tracking" / "decoupling_fr_calf.png").stat().st_size > 10_000
    assert (reduced_results / "payload" / "payload_metrics.png").exists()
    report = (reduced_results / "REPORT.md").read_text()
    for title in ("Horizontal disturbances", "Complex terrains", "Biased payloads"):
        assert title in report
    assert "105" in report  # the paper's numbers are beside ours


def test_a_rerun_reuses_finished_trials(reduced_results):
    before = {p: p.stat().st_mtime_ns for p in (reduced_results / "trials").glob("**/trial*.json")}
    run = _run(reduced_results, "--experiment", "tracking", timeout=300.0)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    assert "'reused': 1" in run.stdout
    after = {p: p.stat().st_mtime_ns for p in before}
    assert after == before
