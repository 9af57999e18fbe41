# Ablation: the original CCMPC exactly, i.e. the defaults without the two Go2 deviations
# (attitude weights, friction 0.6; see ccmpc_node/config.py and docs/ccmpc.md). Same
# values as ccmpc_node.config.ORIGINAL_CCMPC_OVERRIDES (a unit test checks it).
/**/ccmpc:
  ros__parameters:
    mpc:
      state_weights: [0.2, 0.2, 0.0, 0.0, 0.0, 500.0, 0.2, 0.2, 1.0, 20.0, 5.0, 1.0e-06, 0.0]
      friction_coefficient: 0.4
