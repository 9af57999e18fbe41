# Output of the Kalman state estimator, published on /state_estimate at 500 Hz.
# World frame "odom" (REP-105), body frame "base" (x forward, y left, z up).

std_msgs/Header header                   # stamp: time of the LowState used; frame_id "odom"
uint64 tick                              # LowState tick used
geometry_msgs/Pose pose                  # base pose in odom (orientation as a geometry_msgs quaternion: x, y, z, w fields)
float64[3] rpy                           # roll, pitch, yaw, rad
geometry_msgs/Vector3 linear_velocity_world   # base linear velocity, world frame, m/s
geometry_msgs/Vector3 linear_velocity_body    # base linear velocity, body frame, m/s
geometry_msgs/Vector3 angular_velocity_body   # base angular velocity, body frame, rad/s
geometry_msgs/Vector3 angular_velocity_world  # base angular velocity, world frame, rad/s
float64[12] foot_positions               # foot centres, world frame, m, leg order (x, y, z per leg)
float64[4] contact_probability           # estimated contact probability per leg, 0..1
float64[18] covariance_diagonal          # KF covariance diagonal: position (3), velocity (3), feet (12)
float64[12] joint_positions              # measured motor q of the LowState used, rad, motor order
                                         # FR, FL, RR, RL (hip, thigh, calf): the CCMPC needs the
                                         # joint angles of the same tick and so reads one topic, not two
float64 locomotion_since                 # sim time the LLC entered LOCOMOTION, s (its state as of the
                                         # previous tick); NaN while not in LOCOMOTION: the controllers
                                         # start the command ramp and the heading hold from it, on the tick path
