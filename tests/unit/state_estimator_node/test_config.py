

def test_the_relay_uses_the_policy_nodes_timing():
    """The LLC relays the MPC outputs the policy uses: it must know the policy's period and
    MPC latency, which are the policy node's parameters (two homes, kept equal here)."""
    from policy_node.node_config import PolicyNodeConfig
    from state_estimator_node.config import TimingConfig

    timing, policy = TimingConfig(), PolicyNodeConfig()
    assert timing.policy_period_ticks == policy.policy_period_ticks
    assert timing.policy_mpc_latency_ticks == policy.mpc_latency_ticks
