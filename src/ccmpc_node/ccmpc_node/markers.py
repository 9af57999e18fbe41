"""The MPC's plan as markers for RViz and Foxglove (visualization_msgs/MarkerArray, ``odom``).

Three namespaces, one array per published tick (``CcmpcNodeConfig.markers_every_ticks``,
a display rate, off the 500 Hz path):

* ``grf``: an arrow per stance foot from its reference position along its ground
  reaction force, ``FORCE_ARROW_M_PER_N`` metres per newton (swing feet: deleted);
* ``foot_refs``: the four foot references (spheres; stance feet at their anchors, swing
  feet on their way to the foothold);
* ``com_plan``: the predicted centre-of-mass path over the horizon (a line strip through
  the QP's states 1..N; left out on a fallback, whose states are NaN).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from go2_common.constants import NUM_LEGS
from go2_common.conversions import seconds_to_time
from go2_common.names import ODOM_FRAME

#: Arrow length per newton of ground reaction force, m/N (the Go2's ~75 N per stance foot
#: in a trot: 0.15 m).
FORCE_ARROW_M_PER_N = 0.002
_GRF_COLOR = ColorRGBA(r=0.9, g=0.3, b=0.1, a=1.0)
_FOOT_COLOR = ColorRGBA(r=0.1, g=0.5, b=0.9, a=0.8)
_COM_COLOR = ColorRGBA(r=0.2, g=0.8, b=0.2, a=1.0)


def _point(xyz) -> Point:
    return Point(x=float(xyz[0]), y=float(xyz[1]), z=float(xyz[2]))


def _marker(namespace: str, marker_id: int, kind: int, stamp: float, frame: str) -> Marker:
    m = Marker()
    m.header.stamp = seconds_to_time(stamp)
    m.header.frame_id = frame
    m.ns, m.id, m.type, m.action = namespace, marker_id, kind, Marker.ADD
    m.pose.orientation.w = 1.0
    return m


def plan_markers(grf_world: np.ndarray, contact: np.ndarray, foot_position_ref: np.ndarray,
                 state_horizon: np.ndarray, stamp: float, frame: str = ODOM_FRAME) -> MarkerArray:
    """Markers of one MPC output.

    Args:
        grf_world: (4, 3) forces, world, N.  contact: (4,) stance plan (bool).
        foot_position_ref: (4, 3) foot references, world, m.
        state_horizon: (N, 12) predicted states (rpy, p_com, omega, v); NaN on a fallback.
        stamp: sim time of the output, s.
    """
    markers = []
    grf, feet = np.asarray(grf_world, float).reshape(NUM_LEGS, 3), np.asarray(foot_position_ref, float).reshape(NUM_LEGS, 3)
    for leg in range(NUM_LEGS):
        m = _marker("grf", leg, Marker.ARROW, stamp, frame)
        if contact[leg]:
            m.points = [_point(feet[leg]), _point(feet[leg] + FORCE_ARROW_M_PER_N * grf[leg])]
            m.scale.x, m.scale.y, m.scale.z = 0.015, 0.03, 0.04  # shaft and head diameters, head length
            m.color = _GRF_COLOR
        else:
            m.action = Marker.DELETE
        markers.append(m)
    spheres = _marker("foot_refs", 0, Marker.SPHERE_LIST, stamp, frame)
    spheres.points = [_point(f) for f in feet]
    spheres.scale.x = spheres.scale.y = spheres.scale.z = 0.04
    spheres.color = _FOOT_COLOR
    markers.append(spheres)
    path = _marker("com_plan", 0, Marker.LINE_STRIP, stamp, frame)
    com = np.asarray(state_horizon, float)[:, 3:6]
    if np.all(np.isfinite(com)):
        path.points = [_point(p) for p in com]
        path.scale.x = 0.01  # line width
        path.color = _COM_COLOR
    else:
        path.action = Marker.DELETE
    markers.append(path)
    return MarkerArray(markers=markers)
