# Measured state of one Go2 motor (mirrors unitree_go/MotorState field names).

uint8 mode        # MotorCmd.MODE_* the motor is in
float32 q         # joint position, rad
float32 dq        # joint velocity, rad/s
float32 ddq       # joint acceleration, rad/s^2
float32 tau_est   # estimated (applied) joint torque, N m
