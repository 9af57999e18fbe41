"""Closed-loop roll-out of the ``CcmpcController`` on the nonlinear SRBD simulator.

Used by the reference dataset, the benchmark and the tests.  The "measured"
joint positions fed to the controller are kinematically consistent with the
simulated base: each foot sits at its reference position (stance feet are fixed
in the world; swing feet move along the swing trajectory), advanced by the
reference foot velocity over the elapsed time, and ``q = IK(R^T (p_foot - p))``.
The GRFs act at the stance feet's world positions, held constant over a step.
"""

from __future__ import annotations

import numpy as np

from go2_common import leg_kinematics as lk
from go2_common.constants import FOOT_RADIUS, NUM_LEGS
from go2_common.rotations import rotation_matrix_to_quaternion

from .controller import BaseState, CcmpcController, ControllerOutput
from .footholds import nominal_foot_xy
from .rotations import rot_z
from .srbd import SrbdSimulator, SrbdState


def desired_initial_state(command: np.ndarray, height: float, yaw: float = 0.0) -> SrbdState:
    """Base state equal to the desired state of ``command`` (vx, vy, wz; body frame)."""
    Rz = rot_z(yaw)
    v = Rz @ np.array([command[0], command[1], 0.0])
    return SrbdState(
        position=np.array([0.0, 0.0, height]),
        R=Rz,
        lin_vel=v,
        ang_vel=np.array([0.0, 0.0, float(command[2])]),
    )


def nominal_feet_world(state: SrbdState, lateral_offset: float) -> np.ndarray:
    """(4, 3) feet under the nominal foot points, on the ground (z = foot radius)."""
    xy = nominal_foot_xy(lateral_offset)
    feet = np.zeros((NUM_LEGS, 3))
    feet[:, :2] = state.position[:2] + xy @ state.R[:2, :2].T
    feet[:, 2] = FOOT_RADIUS
    return feet


def joints_for_feet(state: SrbdState, feet_world: np.ndarray) -> np.ndarray:
    """(12,) joint angles putting the feet at ``feet_world`` for the base ``state``."""
    rel_b = (feet_world - state.position) @ state.R
    return lk.inverse_kinematics(rel_b, clamp=True)


class SrbdRollout:
    """Runs ``controller`` in closed loop on the SRBD model.

    Args:
        controller: the MPC (its robot parameters are used for the simulator too).
        command: (3,) command (vx, vy, wz).
        state: initial state (default: the desired state of the command).
        substeps: simulator sub-steps per control period.
    """

    def __init__(self, controller: CcmpcController, command: np.ndarray, state: SrbdState | None = None,
                 substeps: int = 4):
        self.ctrl = controller
        self.command = np.asarray(command, dtype=float)
        rp = controller.robot
        self.sim = SrbdSimulator(rp.mass, rp.inertia_body, rp.com_offset_base, controller.g)
        self.state = state if state is not None else desired_initial_state(
            self.command, controller.cfg.mpc.desired_height)
        self.feet = nominal_feet_world(self.state, controller.cfg.footholds.foot_lateral_offset)
        self.q = joints_for_feet(self.state, self.feet)
        self.substeps = int(substeps)
        self.t = 0.0

    def base_state(self) -> BaseState:
        """The simulated base state as the estimator reports it (quaternion w-x-y-z,
        world-frame velocities)."""
        s = self.state
        return BaseState(position=s.position.copy(), lin_vel_world=s.lin_vel.copy(),
                         quat_wxyz=rotation_matrix_to_quaternion(s.R), ang_vel_world=s.ang_vel.copy())

    def control(self) -> ControllerOutput:
        """Run the controller at the current state (no time advance)."""
        return self.ctrl.step(self.base_state(), self.q, self.command, self.t)

    def advance(self, out: ControllerOutput, duration: float, external_force: np.ndarray | None = None) -> None:
        """Apply ``out.grf_world`` for ``duration`` and move the feet along their references."""
        grf = out.grf_world
        feet_app = np.where(out.contact[:, None], out.foot_position_ref, self.feet)
        if external_force is not None:
            # An extra force at the CoM: add it as a fifth "foot" at the CoM.
            com = self.state.position + self.state.R @ self.sim.com
            grf = np.vstack([grf, external_force])
            feet_app = np.vstack([feet_app, com])
        self.state = self.sim.step(self.state, grf, feet_app, duration, self.substeps)
        self.feet = out.foot_position_ref + duration * out.foot_velocity_ref
        self.feet[out.contact] = out.foot_position_ref[out.contact]
        self.q = joints_for_feet(self.state, self.feet)
        self.t += duration

    def run(self, steps: int, period: float) -> list[ControllerOutput]:
        outs = []
        for _ in range(steps):
            out = self.control()
            outs.append(out)
            self.advance(out, period)
        return outs
