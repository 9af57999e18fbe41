# IMU of the Go2 (mirrors unitree_go/IMUState). Mounted at the base frame origin
# orientation (body frame: x forward, y left, z up, REP-103).

float32[4] quaternion     # orientation of the body in the world frame, order w, x, y, z (Unitree convention)
float32[3] gyroscope      # angular velocity in the body frame, rad/s
float32[3] accelerometer  # specific force in the body frame, m/s^2 (reads +9.81 on z at rest)
float32[3] rpy            # roll, pitch, yaw (ZYX Euler angles of the quaternion), rad
