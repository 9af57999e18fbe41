"""scripts/profile_stack.py's reading of py-spy's collapsed stacks (hand-made samples)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[3] / "scripts" / "profile_stack.py"


@pytest.fixture(scope="module")
def profile_stack():
    spec = importlib.util.spec_from_file_location("profile_stack", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_waits_are_counted_apart_and_shares_are_of_the_busy_samples(profile_stack, tmp_path):
    src = tmp_path / "node.py"
    src.write_text("def run():\n    waitset.wait(100)\n    solve()\n    time.sleep(0.1)\n")
    text = "\n".join([
        f"run ({src}:1);run ({src}:2) 50",  # line 2 waits
        f"run ({src}:1);solve ({src}:3) 30",
        f"run ({src}:1);encode ({src}:3) 10",
        f"run ({src}:1);run ({src}:4) 10",  # line 4 sleeps
        "not a sample line",
    ])
    stacks = profile_stack.parse_collapsed(text)
    assert len(stacks) == 4 and sum(c for _, c in stacks) == 100
    report = profile_stack.summarize_stacks(stacks, top=5)
    assert report["samples"] == 100 and report["busy_pct"] == 40.0
    assert report["self"] == [{"frame": f"solve ({tmp_path.name}/node.py:3)", "pct": 75.0},
                              {"frame": f"encode ({tmp_path.name}/node.py:3)", "pct": 25.0}]
    assert report["total"][0] == {"frame": f"run ({tmp_path.name}/node.py)", "pct": 100.0}
