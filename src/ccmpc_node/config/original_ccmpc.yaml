# The original CCMPC's trot parameters (Trivedi et al. 2025, RA-L, reference
# implementation convex_mpc_controller/controller_configs.py), where they differ from
# the CcmpcConfig defaults. Load over the node's parameters, e.g. as a second
# --params-file, or with make_reference_dataset.py --config. Same values as
# ccmpc_node.config.ORIGINAL_CCMPC_OVERRIDES (a unit test checks it); gait, horizon
# and dt stay the paper's (0.4 s trot, N = 10, dt = 0.02 s). Why this is not the
# default yet: ccmpc_node/config.py.
ccmpc:
  ros__parameters:
    mpc:
      state_weights: [0.2, 0.2, 0.0, 0.0, 0.0, 500.0, 0.2, 0.2, 1.0, 20.0, 5.0, 1.0e-06, 0.0]
      force_weight: 1.0e-06
      friction_coefficient: 0.4
      f_max: 0.0
      f_max_weight_multiple: 10.0
    chance:
      max_mass_error: 15.0
      max_foot_position_error: [0.36, 0.36, 0.36]
      feedback_gain: dare
      lqr_state_weights: [1.0e-06, 1.0e-06, 1.0e-06, 10.0, 1.0e-06, 1.0e-06]
      lqr_force_weight: 0.001
      max_tightening: 60.0
