# Output of the RL policy, published on /policy/action at 50 Hz.

std_msgs/Header header     # stamp: sim time of the observation the action was computed from
uint64 tick                # LowState tick of that observation
float64[12] action         # target joint positions a, rad, Unitree motor order
float64 inference_time_ms  # observation building + network inference time, ms
