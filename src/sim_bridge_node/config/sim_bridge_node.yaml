# Parameters of the MuJoCo bridge (sim_bridge_node/config.py documents each one).
sim_bridge:
  ros__parameters:
    mode: lockstep            # lockstep (deterministic) | realtime (wall-clock paced)
    physics_dt: 0.002         # s; 0.002 or 0.001, motor PD law recomputed every step
    initial_pose: lying       # lying | standing | dropped
    scenario: flat            # e.g. "uneven:h=0.04,seed=1+push:fx=50,t=5,dur=0.2"
    friction: 1.0
    seed: 0
    sensor_noise: false
    command_timeout_s: 0.1    # sim s without /lowcmd -> damping (0: never)
    damping_kd: 5.0
    lockstep_timeout_s: 2.0   # wall s to wait for a tick's /lowcmd before stepping anyway
    lockstep_max_consecutive_timeouts: 10   # that many in a row: the stack stopped answering, exit 3 (0: never)
    realtime_factor: 1.0
    realtime_max_lag_ticks: 5 # realtime: more than this many ticks behind the wall clock -> restart pacing from now (no fast-forward)
    duration_s: 0.0           # sim s; 0 = run until shut down
    ground_truth_every: 5     # ticks between /sim/ground_truth messages (5 = 100 Hz, what the monitor samples)
    clock_every: 5            # ticks between /clock messages (5 = 100 Hz: ROS time in 10 ms steps; every node receives /clock, so 500 Hz cost ~5 % of a core)
    render_path: ""           # mp4 path; needs MUJOCO_GL=osmesa
