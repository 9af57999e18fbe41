"""The bridge's physics engines by name, and what each runs at or cannot do.

A module without imports of its own, so that ``bringup.py`` checks its options without
loading an engine.  The back-ends themselves: ``backend.create_simulator``.
"""

from __future__ import annotations

#: The engines a bridge can run (``BridgeConfig.engine``); the first is the default.
ENGINES = ("mujoco", "pybullet")

#: Physics step of each engine when the bridge's ``physics_dt`` is 0, s.  PyBullet's is
#: the only one it runs at: it has no joint armature and damps explicitly, so damping mode
#: on a folded leg oscillates at 0.002 s (sim_bridge_node.pybullet_sim, docs/pybullet.md).
ENGINE_PHYSICS_DT = {"mujoco": 0.002, "pybullet": 0.001}

#: What the PyBullet engine cannot do: (bridge parameter, bringup option, what it needs).
PYBULLET_CANNOT = (
    ("render_path", "--render", "MuJoCo's offscreen renderer"),
    ("viewer", "--viewer", "MuJoCo's live viewer"),
)
