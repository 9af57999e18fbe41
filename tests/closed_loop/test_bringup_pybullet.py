"""Closed loop through the whole ROS stack on the second physics engine:
``bringup.py --engine pybullet --controller mpc_pd --duration 20``.

The same stack, messages and lockstep timing as on MuJoCo; the bridge simulates the Go2 URDF
in PyBullet (docs/pybullet.md).  The Go2 stands up from lying and trots at 0.5 m/s for
17.5 s; the numbers come from the run summary (the bridge's ground truth).
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("pybullet", reason="the PyBullet engine needs pybullet (requirements/base.lock)")

pytestmark = [pytest.mark.dds, pytest.mark.closed_loop]

REPO_ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def summary(tmp_path_factory) -> dict:
    path = tmp_path_factory.mktemp("pybullet") / "summary.json"
    run = subprocess.run([sys.executable, str(REPO_ROOT / "scripts" / "bringup.py"), "--engine", "pybullet",
                          "--controller", "mpc_pd", "--duration", "20", "--summary", str(path)],
                         capture_output=True, text=True, timeout=900, check=False)
    assert run.returncode == 0, run.stdout[-4000:] + run.stderr[-4000:]
    assert "engine pybullet" in run.stdout
    return json.loads(path.read_text())


def test_mpc_pd_stands_up_and_trots_on_pybullet_without_a_fall(summary):
    s = summary
    assert s["bridge"]["engine"] == "pybullet" and s["mode"] == "lockstep"
    assert s["duration_s"] == pytest.approx(20.0, abs=0.01)
    assert s["locomotion_start_s"] is not None and s["locomotion_start_s"] < 4.0
    assert s["fell"] is False and s["safety_stop"] is None
    # 0.5 m/s from t = 2.5 s, after the 1 m/s^2 ramp: about 8.6 m (measured 8.53 m); the
    # MuJoCo run's target for forward tracking, rmse_vx <= 0.10 m/s (measured 0.015).
    assert s["progress_m"] > 7.5
    assert s["rmse_vx"] <= 0.10
    assert s["estimator_vel_rmse"] <= 0.05
    assert s["bridge"]["divergences"] == 0 and s["bridge"]["lockstep_timeouts"] == 0


def test_the_summary_is_the_one_of_a_mujoco_run(summary):
    """The same keys as on MuJoCo (the summary never asks which engine ran)."""
    for key in ("fell", "fall_time_s", "rmse_vx", "rmse_vy", "rmse_wz", "rtf", "progress_m", "lateral_drift_m",
                "heading_drift_deg", "estimator_vel_rmse", "mpc_rate_hz", "llc_rate_hz", "mpc_fallbacks"):
        assert key in summary, key
    assert isinstance(summary["rtf"], float) and summary["rtf"] > 0
    assert summary["mpc_rate_hz"] == pytest.approx(500.0, rel=0.02)
    assert summary["llc_rate_hz"] == pytest.approx(500.0, rel=0.02)
