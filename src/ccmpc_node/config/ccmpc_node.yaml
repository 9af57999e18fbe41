# Parameters of the CCMPC node. Every key is documented in ccmpc_node/config.py
# (gait, footholds, mpc, chance, qp, command_limits) and node_config.py (mode, cmd_vel).
# The controller values must equal those the reference dataset was generated with
# (the CcmpcConfig defaults; tests/unit/test_node_parameter_files.py checks it).
ccmpc:
  ros__parameters:
    mode: lockstep
    cmd_vel: [0.0, 0.0, 0.0]
    gait:
      cycle_time: 0.4
      duty_factor: 0.5
      phase_offsets: [0.0, 0.5, 0.5, 0.0]
      stand_when_idle: false
      idle_command_threshold: 0.02
    footholds: {swing_apex_height: 0.08, velocity_gain: 0.03, centrifugal_term: true,
      max_foothold_offset: 0.15, foot_lateral_offset: 0.0955}
    mpc:
      horizon: 10
      dt: 0.02
      desired_height: 0.3
      state_weights: [2.0, 2.0, 10.0, 2.0, 2.0, 50.0, 0.1, 0.1, 0.3, 1.0, 1.0, 0.2,
        0.0]
      force_weight: 1.0e-05
      force_reference: static
      friction_coefficient: 0.6
      f_min: 0.0
      f_max: 150.0
      discretization: zoh
      gravity: 9.81
    chance:
      chance_constrained: true
      alpha: 0.95
      sigma_multiplier: 3.0
      max_inertia_error: [0.02, 0.06, 0.06]
      max_mass_error: 5.0
      max_foot_position_error: [0.06, 0.06, 0.06]
      max_angular_velocity_error: [0.5, 0.2, 0.01]
      max_linear_velocity_error: [0.5, 0.2, 0.01]
      lqr_state_weights: [1.0, 1.0, 1.0, 10.0, 10.0, 10.0]
      lqr_force_weight: 0.01
      max_tightening: 30.0
      tighten_first_step: false
    qp: {eps_abs: 0.001, eps_rel: 0.001, max_iter: 200, time_limit_s: 0.0, rho: 0.1,
      sigma: 1.0e-06, relaxation: 1.6, check_termination: 5, adaptive_rho: true, scaling: 0,
      polishing: false, warm_starting: true, max_accepted_residual: 0.5}
    command_limits:
      vx: [-0.5, 1.0]
      vy: [-0.5, 0.5]
      wz: [-1.0, 1.0]
    fallback_max_age: 0.1
