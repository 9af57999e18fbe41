<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>ccmpc_node</name>
  <version>0.1.0</version>
  <description>Chance-constrained convex MPC of the Go2: GRFs, feed-forward torques and motion reference at 500 Hz.</description>
  <maintainer email="maintainers@go2-decoupled.dev">Go2 decoupled locomotion maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>go2_msgs</exec_depend>
  <exec_depend>go2_common</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>visualization_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
