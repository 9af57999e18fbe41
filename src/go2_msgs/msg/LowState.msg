# Low-level state of the Go2 (robot or bridge output), published on /lowstate at 500 Hz.
# motor_state is in Unitree motor order: FR, FL, RR, RL legs, each (hip, thigh, calf).

std_msgs/Header header     # stamp: sim (or robot) time of the measurement; frame_id "base"
uint64 tick                # 2 ms control tick counter, starts at 0
MotorState[12] motor_state
IMUState imu_state
float32[4] foot_force      # foot contact normal force, N, leg order FR, FL, RR, RL (0 in swing)
