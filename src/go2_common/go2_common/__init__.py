"""ROS-free core shared by all Go2 nodes: model, constants, kinematics, configs."""
