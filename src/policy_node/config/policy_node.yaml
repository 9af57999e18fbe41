# Parameters of the policy node: only what differs from the defaults of
# policy_node/node_config.py (PolicyNodeConfig), where every key is documented.
/**/policy:
  ros__parameters:
    mode: lockstep
