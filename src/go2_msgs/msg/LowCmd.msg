# Low-level command for the 12 motors of the Go2 (bridge or robot input), published on /lowcmd.
# motor_cmd is in Unitree motor order: FR, FL, RR, RL legs, each (hip, thigh, calf);
# index = 3 * leg + joint.

std_msgs/Header header   # stamp: sim (or robot) time the command was computed for; frame_id unused
uint64 tick              # 2 ms control tick this command belongs to (matches LowState.tick)
MotorCmd[12] motor_cmd
