#!/usr/bin/env python3
"""The paper's experiments through the full ROS stack: ``python3 scripts/run_experiments.py``.

    python3 scripts/run_experiments.py --experiment {tracking,push,terrain,payload,biased_payload,all}
        [--controllers ours,baseline,baseline_dr[,mpc_pd]] [--trials 10] [--out results]
        [--jobs 1 | --ray [HEAD:PORT]] [--sweep ccmpc.KEY=V1,V2 ...] [--seed 0] [--reduced]
        [--report-only]

Each trial is one ``scripts/bringup.py`` run with its own rosbag2; results,
tables, plots and ``REPORT.md`` go to ``--out``.  Rerunning skips finished
trials.  ``--ray`` runs them on a Ray cluster (nodes started with
scripts/ray_node.py), ``--sweep`` a grid of CCMPC parameters: docs/cluster.md.
``--help`` lists every option.  The implementation is
``go2_bringup.experiments`` (protocols, runner, analysis, report).  Sets the
environment up first when due (see scripts/project_env.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    from go2_bringup.experiments.cli import main as experiments_main

    return experiments_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
