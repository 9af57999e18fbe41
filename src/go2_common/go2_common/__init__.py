"""Core shared by all Go2 nodes: model, constants, kinematics, configs, the controller registry
(ROS-free except conversions, ros_support, tick_node and command_input)."""
