# Battery management command (unitree_sdk2 BmsCmd_).
uint8 off
uint8[3] reserve
