# A call of a Go2 RPC service (unitree_sdk2 Request_).
RequestHeader header
string parameter   # JSON
uint8[] binary
