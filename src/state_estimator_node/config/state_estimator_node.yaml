# Parameters of the state estimator + LLC node. Every key is documented in
# state_estimator_node/config.py (estimator, contact, LLC, safety) and node.py (timing).
state_estimator:
  ros__parameters:
    mode: lockstep
    mpc_latency_ticks: 2
    policy_latency_ticks: 1
    policy_period_ticks: 10
    input_timeout_s: 2.0
    first_tick_timeout_s: 60.0
    odom_every_ticks: 10
    kalman:
      dt: 0.002
      max_dt: 0.02
      backend: fast
      process_noise_position: 0.001
      process_noise_velocity: 0.0098
      process_noise_foot: 0.002
      measurement_noise_foot_position: 0.001
      measurement_noise_foot_velocity: 0.1
      measurement_noise_foot_height: 0.001
      swing_noise_factor: 1000.0
      blend_swing_measurements: true
      initial_position_variance: 0.0001
      initial_velocity_variance: 0.01
      initial_foot_variance: 0.0001
      initial_xy: [0.0, 0.0]
      ground_height: 0.0
      foot_radius: 0.022
      rolling_feet: true
    contact: {force_low_N: 5.0, force_high_N: 30.0, schedule_weight: 0.5, trust_window: 0.2,
      stance_duration_s: 0.2, use_schedule: true, use_foot_force: true, fallback_probability: 1.0}
    llc: {controller: ours, kp: 28.0, kd: 1.0, mpc_pd_velocity_reference: true,
      mpc_pd_damping_compensation: 2.0, clip_to_limits: true}
    safety: {damping_kd: 2.0, stand_kp: 50.0, stand_kd: 3.0, stand_up_duration_s: 1.8,
      auto_stand_up: true, passive_duration_s: 0.2, auto_locomotion: true, hold_duration_s: 0.5,
      max_mpc_age_ticks: 10, max_policy_age_ticks: 25, mpc_required_for_baseline: true,
      max_lowstate_age_s: 0.02, fall_projected_gravity_z: -0.5, fall_min_base_height_m: 0.15,
      damp_on_invalid_input: true, damp_on_out_of_order: false, quaternion_norm_tolerance: 0.1,
      transition_log_size: 1000}
