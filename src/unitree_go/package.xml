<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>unitree_go</name>
  <version>0.1.0</version>
  <description>The Unitree Go2's low-level DDS interface (unitree_sdk2's IDL, as unitree_ros2's unitree_go package defines it): LowCmd, LowState and their parts, wire-identical, so that the ROS topic /lowcmd is the robot's DDS topic rt/lowcmd (type unitree_go::msg::dds_::LowCmd_). Only the low-level messages are defined here; a native unitree_ros2 install's unitree_go takes its place.</description>
  <maintainer email="maintainers@go2-decoupled.dev">Go2 decoupled locomotion maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>

  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>

  <export>
    <build_type>ament_cmake</build_type>
  </export>
</package>
