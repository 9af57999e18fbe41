# The body IMU (unitree_sdk2 IMUState_): quaternion (w, x, y, z) of the body in the world,
# gyroscope in rad/s and accelerometer in m/s^2 in the body frame, rpy in rad, temperature
# in deg C.
float32[4] quaternion
float32[3] gyroscope
float32[3] accelerometer
float32[3] rpy
int8 temperature
