# Parameters of the state estimator + LLC node: only what differs from the defaults of
# state_estimator_node/config.py (TimingConfig; StateEstimatorConfig: kalman, contact,
# llc, safety), where every key is documented.
/**/state_estimator:
  ros__parameters:
    mode: lockstep
