# Parameters of the CCMPC node: only what differs from the defaults of the config
# dataclasses (ccmpc_node/config.py: gait, footholds, mpc, chance, qp,
# command_limits; node_config.py: mode, cmd_vel), where every key is documented.
# The controller values must equal those the reference dataset was generated with
# (tests/unit/test_node_parameter_files.py checks it).
/**/ccmpc:
  ros__parameters:
    mode: lockstep
    cmd_vel: [0.0, 0.0, 0.0]
