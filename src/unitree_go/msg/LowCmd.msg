# Low-level command of the Go2 (unitree_sdk2 LowCmd_), DDS topic rt/lowcmd (ROS /lowcmd).
# head = (0xFE, 0xEF), level_flag = 0xFF (low level). motor_cmd: 20 entries of which the
# first 12 drive the legs, in the order FR, FL, RR, RL, each (hip, thigh, calf).
# crc: CRC-32/MPEG-2 over the C struct's first 202 little-endian 32-bit words
# (go2_common.unitree_interface).
uint8[2] head
uint8 level_flag
uint8 frame_reserve
uint32[2] sn
uint32[2] version
uint16 bandwidth
MotorCmd[20] motor_cmd
BmsCmd bms_cmd
uint8[40] wireless_remote
uint8[12] led
uint8[2] fan
uint8 gpio
uint32 reserve
uint32 crc
