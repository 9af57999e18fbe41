"""A minimal /lowcmd responder: answers each /lowstate with a PD hold of a joint pose.

For testing and benchmarking the bridge alone (``ros2 run sim_bridge_node
lowcmd_responder``): it answers LowState tick k with a LowCmd of tick k that holds
``constants.DEFAULT_JOINT_POSITIONS`` (parameters ``kp``, ``kd``), doing nothing else,
so the lockstep tick rate it achieves is the bridge's own real-time factor.
"""

from __future__ import annotations


from go2_common import constants as C
from go2_common.fast_cdr import decode_lowstate, encode_lowcmd
from go2_common.ros_support import CONTROL_QOS, run_tick_node
from go2_common.tick_node import TickNode
from go2_common.types import MotorCommand
from go2_common.names import LOWCMD, LOWSTATE
from go2_msgs.msg import LowCmd, LowState


class LowCmdResponder(TickNode):
    def __init__(self, **node_kwargs) -> None:
        super().__init__("lowcmd_responder", **node_kwargs)
        self.kp = float(self.declare_parameter("kp", 40.0).value)
        self.kd = float(self.declare_parameter("kd", 1.0).value)
        self._cmd = MotorCommand.hold(C.DEFAULT_JOINT_POSITIONS, kp=self.kp, kd=self.kd)
        self._pub = self.create_publisher(LowCmd, LOWCMD, CONTROL_QOS)
        self.create_decoded_subscription(LowState, LOWSTATE, decode_lowstate, self._on_lowstate,
                                         CONTROL_QOS)
        self.answered = 0

    def _on_lowstate(self, state) -> None:
        self._cmd.tick, self._cmd.stamp = state.tick, state.stamp
        self._pub.publish(encode_lowcmd(self._cmd))
        self.answered += 1

    def run(self, executor) -> None:
        while self.running():
            self.spin_ticks(0.1, executor)
            self.spin_others(executor)


def main(args=None) -> None:
    run_tick_node(LowCmdResponder, args)


if __name__ == "__main__":
    main()
