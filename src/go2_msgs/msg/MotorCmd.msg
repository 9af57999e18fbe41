# Command of one Go2 motor (mirrors unitree_go/MotorCmd field names).
# The motor driver applies, every physics step:
#   tau_motor = tau + kp * (q - q_meas) + kd * (dq - dq_meas), clamped to the torque limit.

uint8 MODE_OFF = 0       # motor outputs no torque (joint free)
uint8 MODE_SERVO = 1     # PD + feed-forward law above (damping = servo with kp 0, kd > 0, tau 0)

uint8 mode      # MODE_*
float32 q       # target joint position, rad
float32 dq      # target joint velocity, rad/s
float32 tau     # feed-forward torque, N m
float32 kp      # position gain, N m / rad   (0 .. 500)
float32 kd      # velocity gain, N m s / rad (0 .. 50)
