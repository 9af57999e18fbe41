"""Names of the topics and frames that more than one node uses (ROS-free; one home each).

Frames follow REP 105: ``odom`` (the estimator's drifting world frame) -> ``base_link``
(the Go2's base: x forward, y left, z up); the simulator's ground truth has frames of its
own, ``world`` -> ``base_link_gt``, so that it never mixes with the estimate in /tf.
"""

from __future__ import annotations

#: The LLC's relay of the policy's inputs at the policy's rate (state_estimator_node):
#: the LowState of each policy tick, and the MPC outputs the policy may use at it.
POLICY_INPUT_LOWSTATE = "/policy/input/lowstate"
POLICY_INPUT_MPC_OUTPUT = "/policy/input/ccmpc_output"

ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
WORLD_FRAME = "world"
GROUND_TRUTH_BASE_FRAME = "base_link_gt"
