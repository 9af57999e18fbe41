<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>unitree_api</name>
  <version>0.1.0</version>
  <description>The request/response messages of the Go2's RPC services (unitree_sdk2's unitree_api IDL, as unitree_ros2 defines it): ROS /api/&lt;service&gt;/request and /response are DDS rt/api/&lt;service&gt;/request and /response. Used to release the robot's sport mode (motion_switcher) before low-level control. A native unitree_ros2 install's unitree_api takes its place.</description>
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
