<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>sim_bridge_node</name>
  <version>0.1.0</version>
  <description>Simulation bridge (MuJoCo or PyBullet) emulating the Go2 low-level motor interface (/lowcmd -> /lowstate).</description>
  <maintainer email="maintainers@go2-decoupled.dev">Go2 decoupled locomotion maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>go2_msgs</exec_depend>
  <exec_depend>go2_common</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>unitree_go</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
