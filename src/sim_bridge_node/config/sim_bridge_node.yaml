# Parameters of the sim bridge (MuJoCo or PyBullet): only what differs from the defaults of
# sim_bridge_node/config.py (BridgeConfig), where every key is documented.
/**/sim_bridge:
  ros__parameters:
    mode: lockstep
    ground_truth_every: 5     # 100 Hz, what the run monitor samples (default 1: every tick)
    clock_every: 5            # 100 Hz: ROS time in 10 ms steps; every node receives /clock
