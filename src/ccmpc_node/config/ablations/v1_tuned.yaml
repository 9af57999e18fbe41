# Ablation: this project's CCMPC values before it took the original CCMPC's
# (MIT Cheetah weights re-tuned for the Go2, friction 0.6, f_max 150 N, mass and foot
# errors of 5 kg / 6 cm, finite-horizon LQR gains per contact plan), where they differ
# from the CcmpcConfig defaults. Same values as ccmpc_node.config.V1_TUNED_OVERRIDES
# (a unit test checks it). Use with make_reference_dataset.py --config.
/**/ccmpc:
  ros__parameters:
    mpc:
      state_weights: [2.0, 2.0, 10.0, 2.0, 2.0, 50.0, 0.1, 0.1, 0.3, 1.0, 1.0, 0.2, 0.0]
      force_weight: 1.0e-05
      friction_coefficient: 0.6
      f_max: 150.0
    chance:
      max_mass_error: 5.0
      max_foot_position_error: [0.06, 0.06, 0.06]
      feedback_gain: finite_horizon
      lqr_state_weights: [1.0, 1.0, 1.0, 10.0, 10.0, 10.0]
      lqr_force_weight: 0.01
      max_tightening: 30.0
