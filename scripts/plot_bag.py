#!/usr/bin/env python3
"""PNG plots of a bag of the stack: ``python3 scripts/plot_bag.py BAG_DIR [-o OUT_DIR] [--leg FR]``.

Base velocity vs command, MPC ground reaction forces, feed-forward torques, one leg's
joint positions vs policy action vs MPC reference, and the contact schedule; each plot
is skipped with a note when its topics are not in the bag.  ``--help`` lists the
options (topic names, ``--cmd-vel``, time axis).  The implementation is
``go2_tools.plot_bag`` (also ``ros2 run go2_tools plot_bag``).  Sets the environment
up first when due (see scripts/project_env.py).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import project_env  # noqa: E402  (standard library only)


def main() -> int:
    project_env.ensure_environment()
    from go2_tools.plot_bag import main as plot_main

    return plot_main(sys.argv[1:])


if __name__ == "__main__":
    sys.exit(main())
