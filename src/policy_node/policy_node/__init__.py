"""Go2 RL motion-tracking policy: observation/action definitions shared by training and the
50 Hz inference node, the MuJoCo PPO training environment, and the node (``node.py``)."""
