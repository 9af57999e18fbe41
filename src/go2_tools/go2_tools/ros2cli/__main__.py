"""``python -m go2_tools.ros2cli ...`` (what ``bin/ros2`` runs)."""

import sys

from .main import main

sys.exit(main())
