# Parameters of the policy node; every key is documented in policy_node/node_config.py.
policy:
  ros__parameters:
    mode: lockstep
    policy: ours              # ours | baseline | baseline_dr (policies/<policy>/policy.pt)
    policy_path: ""           # explicit TorchScript file; overrides `policy`
    policy_period_ticks: 10   # 50 Hz at 500 Hz LowState ticks
    mpc_latency_ticks: 1      # observation of tick k uses the MPC output of tick k-1
    input_timeout_s: 2.0      # lockstep: wall s to wait for that MPC output
    first_tick_timeout_s: 60.0  # lockstep, first tick: wall s to wait until an MPC output arrived
    max_mpc_age_ticks: 10     # realtime: oldest usable MPC output (ticks behind the due one)
    cmd_vel: [0.0, 0.0, 0.0]  # initial command until /cmd_vel arrives
    timing_log_period_s: 10.0
