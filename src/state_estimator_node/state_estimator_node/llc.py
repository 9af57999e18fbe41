"""Low-level controller (LLC): the per-motor command of the decoupled controller.

The bridge (motor driver) applies ``tau_motor = tau + kp (q - q_meas) + kd (dq -
dq_meas)``; the LLC sends, for every motor::

    q = a,  dq = 0,  kp = Kp (28),  kd = Kd (1),  tau = tau_ff

so the applied torque is the paper's ``Kp (a - q) - Kd qdot + tau_ff``.  Where
``a`` and ``tau_ff`` come from depends on the controller variant:

=============  ============================  ==================
variant        a (target joint positions)    tau_ff
=============  ============================  ==================
``ours``       policy action                 MPC ``tau_ff``
``baseline``   policy action                 0
``baseline_dr`` policy action                0
``mpc_pd``     MPC ``q_ref`` (no policy)     MPC ``tau_ff`` + ``D dq_ref``
=============  ============================  ==================

``mpc_pd`` is the classic MPC controller, whose joint PD tracks the MPC's joint
trajectory.  With ``mpc_pd_velocity_reference`` (default) it sends ``dq = dq_ref``
(the MPC's reference joint velocities) and adds ``D dq_ref`` to ``tau``
(``mpc_pd_damping_compensation`` ``D``: the joints' viscous damping, 2 N m s/rad
in the model), so the motor torque is ``Kp (q_ref - q) + Kd (dq_ref - dq) +
tau_ff + D dq_ref`` and, net of the joint damping ``-D dq``, the legs follow the
planned motion with ``tau_ff`` acting as planned.  With ``dq = 0`` and no
compensation, ``Kd + D = 3 N m s/rad`` brake every planned joint motion: a swing
joint at 10 rad/s gets -30 N m against ``Kp = 28`` N m/rad, so the swing foot lags
its reference by ~(Kd + D) / Kp ~ 0.1 s of a 0.2 s swing (it lands 6 cm short,
late and hard), and each stance leg's sweep is braked by ~10 N.  The policy
variants keep ``dq = 0`` and no compensation (the paper's LLC; the policy is
trained with it), except ``ours`` with ``ours_velocity_reference``, which gets the same
velocity reference as ``mpc_pd`` (for a policy trained with it: ``velocity_feedforward``
in its metadata, ``policy_node/env.py``).

With ``clip_to_limits`` the target is clipped to the joint limits and the torque
to the motor torque limits (``go2_common.constants``), so the bridge never
rejects the command; in-range values pass bit-for-bit.
"""

from __future__ import annotations

import numpy as np

from go2_common import controllers
from go2_common.constants import (
    JOINT_LOWER_LIMITS,
    JOINT_UPPER_LIMITS,
    JOINT_VELOCITY_LIMIT,
    NUM_JOINTS,
    TORQUE_LIMITS,
)
from go2_common.types import MOTOR_MODE_SERVO, MotorCommand

from state_estimator_node.config import LLCConfig

_SERVO = np.full(NUM_JOINTS, MOTOR_MODE_SERVO)
_Q_MID = 0.5 * (JOINT_LOWER_LIMITS + JOINT_UPPER_LIMITS)
_Q_HALF_RANGE = 0.5 * (JOINT_UPPER_LIMITS - JOINT_LOWER_LIMITS)

__all__ = ["LowLevelController", "MotorCommand", "variant_needs_policy", "variant_uses_mpc"]


def variant_needs_policy(variant: str) -> bool:
    """Whether the variant's target positions come from the policy."""
    return controllers.spec(variant).needs_policy


def variant_uses_mpc(variant: str) -> bool:
    """Whether the LLC itself reads the MPC output (tau_ff or q_ref) for this variant."""
    return controllers.spec(variant).feedforward


class LowLevelController:
    """Builds the ``MotorCommand`` of one tick from the latest policy action and MPC output."""

    def __init__(self, config: LLCConfig | None = None):
        self.config = config if config is not None else LLCConfig()
        self.variant = self.config.controller
        self._kp = np.full(NUM_JOINTS, float(self.config.kp))
        self._kd = np.full(NUM_JOINTS, float(self.config.kd))
        #: Number of commands in which some q or tau was clipped to its limit.
        self.clipped_commands = 0

    def set_gains(self, kp: float, kd: float) -> None:
        """The position and velocity gains of the commands from now on (N m/rad, N m s/rad)."""
        self.config.kp, self.config.kd = float(kp), float(kd)
        self._kp[:] = self.config.kp
        self._kd[:] = self.config.kd

    @property
    def needs_policy(self) -> bool:
        return variant_needs_policy(self.variant)

    @property
    def uses_mpc(self) -> bool:
        return variant_uses_mpc(self.variant)

    def _velocity_reference(self, dq_ref: np.ndarray | None, tau: np.ndarray) -> np.ndarray | None:
        """``dq`` to send for the MPC's ``dq_ref`` (clipped to the velocity limit; None where
        it is missing or not finite: dq = 0), adding ``D dq_ref`` to ``tau`` in place."""
        if dq_ref is None:
            return None
        dq = np.array(dq_ref, dtype=float)
        if dq.shape != (NUM_JOINTS,) or not np.isfinite(dq).all():
            return None
        np.clip(dq, -JOINT_VELOCITY_LIMIT, JOINT_VELOCITY_LIMIT, out=dq)
        if self.config.mpc_pd_damping_compensation:
            tau += self.config.mpc_pd_damping_compensation * dq
        return dq

    def compute(
        self,
        action: np.ndarray | None,
        tau_ff: np.ndarray | None,
        q_ref: np.ndarray | None,
        tick: int = 0,
        stamp: float = 0.0,
        dq_ref: np.ndarray | None = None,
    ) -> MotorCommand:
        """The command for this tick.

        Args:
            action: (12,) policy target joint positions, rad (unused by ``mpc_pd``).
            tau_ff: (12,) MPC feed-forward torques, N m (unused by the baselines).
            q_ref: (12,) MPC reference joint positions, rad (used by ``mpc_pd`` only).
            tick, stamp: the LowState tick / time the command answers.
            dq_ref: (12,) MPC reference joint velocities, rad/s (``mpc_pd`` with
                ``mpc_pd_velocity_reference`` only; None: dq = 0).

        Raises:
            ValueError: an input the variant needs is None (the safety state machine
                only calls this when they are present and fresh).
        """
        variant = self.variant
        dq = None
        if variant == "mpc_pd":
            if q_ref is None or tau_ff is None:
                raise ValueError("mpc_pd needs the MPC q_ref and tau_ff")
            q = np.array(q_ref, dtype=float)
            tau = np.array(tau_ff, dtype=float)
            if self.config.mpc_pd_velocity_reference:
                dq = self._velocity_reference(dq_ref, tau)
        else:
            if action is None:
                raise ValueError(f"{variant} needs a policy action")
            q = np.array(action, dtype=float)
            if variant == "ours":
                if tau_ff is None:
                    raise ValueError("ours needs the MPC tau_ff")
                tau = np.array(tau_ff, dtype=float)
                if self.config.ours_velocity_reference:
                    dq = self._velocity_reference(dq_ref, tau)
            else:  # baseline, baseline_dr
                tau = np.zeros(NUM_JOINTS)
        if self.config.clip_to_limits:
            clipped = False
            # |q - mid| <= half-range and |tau| <= limit, one reduction each (cheap in range).
            if float((np.abs(q - _Q_MID) - _Q_HALF_RANGE).max()) > 0.0:
                np.minimum(np.maximum(q, JOINT_LOWER_LIMITS, out=q), JOINT_UPPER_LIMITS, out=q)
                clipped = True
            if float((np.abs(tau) - TORQUE_LIMITS).max()) > 0.0:
                np.minimum(np.maximum(tau, -TORQUE_LIMITS, out=tau), TORQUE_LIMITS, out=tau)
                clipped = True
            self.clipped_commands += clipped
        return MotorCommand(
            tick=int(tick),
            stamp=float(stamp),
            q=q,
            dq=np.zeros(NUM_JOINTS) if dq is None else dq,
            kp=self._kp.copy(),
            kd=self._kd.copy(),
            tau=tau,
            mode=_SERVO.copy(),
        )
