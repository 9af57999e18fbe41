# Beyond the paper: the MPC's external horizontal force estimate (ccmpc_node/disturbance.py)
# on top of the defaults. The estimate enters the SRBD model as a constant force at the CoM,
# which makes the MPC's velocity tracking offset-free under a sustained push.
/**/ccmpc:
  ros__parameters:
    external_force:
      enabled: true
