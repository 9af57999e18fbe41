cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)

# Stand-in for ros2/geometry2's tf2_msgs, which the ROS 2 PyPI wheels lack: the TFMessage
# message only (/tf, /tf_static), with upstream's definition, so that it is
# wire-compatible (same type name, same fields, same type hash) with RViz, Foxglove and
# every tf2 listener.  Upstream's services and actions (FrameGraph, LookupTransform) and
# TF2Error are not needed by the stack and are left out.
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(geometry_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/TFMessage.msg"
  DEPENDENCIES geometry_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
