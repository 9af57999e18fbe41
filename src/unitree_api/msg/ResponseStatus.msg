# 0: success; 3xxx: RPC errors (unitree_sdk2 rpc/internal).
int32 code
