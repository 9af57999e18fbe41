# identity: the call (id, unique per call) and the API it calls; lease and policy as unitree_sdk2 sets them.
RequestIdentity identity
RequestLease lease
RequestPolicy policy
