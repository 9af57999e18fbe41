"""The ROS 2 node of ``go2_tools.robot_state_publisher`` (see there)."""

from __future__ import annotations

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from go2_common.conversions import transform_stamped
from go2_common.names import JOINT_STATES, ROBOT_DESCRIPTION, TF, TF_STATIC
from go2_common.ros_support import run_spinning_node
from go2_common.urdf import GO2_URDF_PATH
from go2_tools.robot_state_publisher import JointTransforms, UrdfError

#: As ROS 2's robot_state_publisher: late joiners (RViz, Foxglove) still get the model and
#: the static frames.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)


class RobotStatePublisher(Node):
    def __init__(self, **kwargs) -> None:
        super().__init__("robot_state_publisher", **kwargs)
        urdf = self.declare_parameter("robot_description", GO2_URDF_PATH.read_text()).value
        self.transforms = JointTransforms(urdf)  # UrdfError: a clear message, no node
        self._pub_description = self.create_publisher(String, ROBOT_DESCRIPTION, LATCHED)
        self._pub_static = self.create_publisher(TFMessage, TF_STATIC, LATCHED)
        self._pub_tf = self.create_publisher(TFMessage, TF, 10)
        self.create_subscription(JointState, JOINT_STATES, self._on_joint_states, 10)
        self._pub_description.publish(String(data=urdf))
        self._pub_static.publish(TFMessage(transforms=[
            transform_stamped(0.0, j.parent, j.child, *self.transforms.transform(j)) for j in self.transforms.fixed]))
        self.rejected = 0
        self.get_logger().info(f"{len(self.transforms.moving)} moving and {len(self.transforms.fixed)} fixed "
                               "joints; publishing /robot_description, /tf_static and /tf from /joint_states")

    def _on_joint_states(self, msg: JointState) -> None:
        if len(msg.name) != len(msg.position):
            self.rejected += 1
            self.get_logger().warn(f"/joint_states with {len(msg.name)} names and {len(msg.position)} "
                                   "positions ignored", throttle_duration_sec=1.0)
            return
        stamp = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        transforms = [transform_stamped(stamp, joint.parent, joint.child, xyz, quat)
                      for joint, xyz, quat in self.transforms.moving_transforms(msg.name, msg.position)]
        if transforms:
            self._pub_tf.publish(TFMessage(transforms=transforms))


def run(args=None) -> None:
    run_spinning_node(RobotStatePublisher, args, setup_errors=(UrdfError,))
