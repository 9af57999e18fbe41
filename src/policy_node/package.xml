<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>policy_node</name>
  <version>0.1.0</version>
  <description>RL motion-tracking policy of the Go2 (50 Hz inference node) and its MuJoCo PPO training code.</description>
  <maintainer email="maintainers@go2-decoupled.dev">Go2 decoupled locomotion maintainers</maintainer>
  <license>BSD-3-Clause</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>go2_msgs</exec_depend>
  <exec_depend>go2_common</exec_depend>
  <exec_depend>ccmpc_node</exec_depend>  <!-- reference dataset loader (training) -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
