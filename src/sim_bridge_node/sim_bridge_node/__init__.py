"""MuJoCo bridge emulating the Go2 low-level motor interface (ROS-free core in ``simulator``)."""
