"""Live view in Foxglove: the stack's topics on a Foxglove WebSocket server (foxglove-sdk).

Stands in for ``ros-jazzy-foxglove-bridge`` (not in the ROS wheels).  Each ROS topic of
``DEFAULT_TOPICS`` that has a publisher becomes a Foxglove channel with the ``ros2msg``
schema of its type (the complete definition, as rosbag2 writes it into MCAP) and the
``cdr`` message encoding; the messages are forwarded as the raw CDR bytes DDS delivered,
so nothing is decoded or re-encoded on the way.  Latched topics (``/robot_description``,
``/tf_static``: transient-local publishers) are sent again to every client that
subscribes, as a late-joining ROS subscriber would get them.  Open Foxglove, "Open connection",
``ws://HOST:PORT`` (default ``ws://127.0.0.1:8765``), and load
``docs/foxglove_layout.json``.

``bringup.py --foxglove [PORT]`` runs it as the ``foxglove`` process
(``_foxglove_bridge_node.py``), at normal priority: it only observes.
"""

from __future__ import annotations

from go2_common import names
from go2_tools import interfaces

#: What a user wants to see: the model and frames, the MPC's plan, the odometry (estimate
#: and ground truth), the command, the controller state and the diagnostics.  The 500 Hz
#: control topics are left out (a viewer does not need them; the node's ``topics`` parameter adds them).
#: Relative names are the node's namespace's (bringup's --namespace).
DEFAULT_TOPICS = (names.ROBOT_DESCRIPTION, names.TF, names.TF_STATIC, names.JOINT_STATES,
                  names.MPC_MARKERS, names.ODOM, names.GROUND_TRUTH, names.CMD_VEL,
                  names.CONTROLLER_STATUS, names.DIAGNOSTICS, names.DIAGNOSTICS_AGG)
DEFAULT_PORT = 8765


def ros2msg_schema(type_name: str) -> tuple[str, bytes]:
    """(schema name, schema data) of a ROS message type for Foxglove's ``ros2msg`` encoding:
    ``pkg/msg/Type`` and its complete definition (dependencies appended)."""
    return type_name, interfaces.full_message_definition(type_name).encode()


def main(args=None) -> None:
    from go2_tools._foxglove_bridge_node import main as run  # noqa: PLC0415 (rclpy, foxglove)

    run(args)


if __name__ == "__main__":
    main()
