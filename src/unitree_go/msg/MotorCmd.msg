# One motor's command (unitree_sdk2 MotorCmd_). The motor applies
#   tau_motor = tau + kp * (q - q_measured) + kd * (dq - dq_measured)
# (joint side: rad, rad/s, N m, N m/rad, N m s/rad).
# mode 0x01: servo (FOC); 0x00: off. q = 2.146e9 (PosStopF) and dq = 16000.0 (VelStopF)
# mean "no position / velocity target".
uint8 mode
float32 q
float32 dq
float32 tau
float32 kp
float32 kd
uint32[3] reserve
