#!/usr/bin/env python3
"""Start or stop this machine's Ray node for experiment sweeps: ``python3 scripts/ray_node.py``.

    python3 scripts/ray_node.py --head [--port 6379] [--slots N]      # the head (also runs trials)
    python3 scripts/ray_node.py --address HEAD:6379 [--slots N]       # a worker node
    python3 scripts/ray_node.py --stop                                 # every Ray node of this machine

Then ``python3 scripts/run_experiments.py --ray HEAD:6379`` on the head runs the trials
on every node's slots.  The node runs inside the project's environment (set up first when
due, see scripts/project_env.py), so every trial runs this checkout.  docs/cluster.md
covers clusters of several machines; ``--help`` lists every option.
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    from go2_bringup.experiments.cluster import node_main  # noqa: PLC0415

    return node_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
