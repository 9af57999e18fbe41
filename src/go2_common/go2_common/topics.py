"""Names of the topics that more than one node uses (ROS-free; one home for each name)."""

from __future__ import annotations

#: The LLC's relay of the policy's inputs at the policy's rate (state_estimator_node):
#: the LowState of each policy tick, and the MPC outputs the policy may use at it.
POLICY_INPUT_LOWSTATE = "/policy/input/lowstate"
POLICY_INPUT_MPC_OUTPUT = "/policy/input/ccmpc_output"
