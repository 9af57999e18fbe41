"""Unitree Go2 constants: joint names, motor order, default pose, limits.

Every array in this project that is indexed by joint uses the Unitree motor
order ``FR, FL, RR, RL`` and, per leg, ``(hip, thigh, calf)``; index
``3 * leg + joint``.  Legs are indexed the same way everywhere (``LEG_NAMES``).

Sources of the numbers (kept next to each value):

* [MJCF]  mujoco_menagerie ``unitree_go2/go2.xml`` (BSD-3-Clause), kinematic
  offsets, joint ranges and actuator force ranges.
* [URDF]  unitreerobotics ``unitree_ros/robots/go2_description`` URDF.
* [SDK]   unitree_sdk2 / unitree_legged_sdk, motor order and LowCmd fields.
* [RLGYM] unitree_rl_gym ``go2_config.py`` default joint angles (legged_gym).
"""

from __future__ import annotations

import numpy as np

#: Leg names in Unitree motor order [SDK].
LEG_NAMES: tuple[str, ...] = ("FR", "FL", "RR", "RL")
#: Joint names within a leg.
JOINT_TYPES: tuple[str, ...] = ("hip", "thigh", "calf")
NUM_LEGS = 4
NUM_JOINTS = 12

#: Joint names in motor order, matching the MJCF joint names, e.g. ``FR_hip_joint``.
JOINT_NAMES: tuple[str, ...] = tuple(
    f"{leg}_{joint}_joint" for leg in LEG_NAMES for joint in JOINT_TYPES
)
#: Foot names (MJCF sites/geoms ``FR_foot`` ...), in leg order.
FOOT_NAMES: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES)

#: +1 for left legs, -1 for right legs (lateral sign), in leg order.
LEG_SIDE_SIGN = np.array([-1.0, 1.0, -1.0, 1.0])
#: +1 for front legs, -1 for rear legs, in leg order.
LEG_FORE_SIGN = np.array([1.0, 1.0, -1.0, -1.0])

# --- Kinematic offsets [MJCF], metres, base frame (x forward, y left, z up) ---
#: Hip joint position relative to the base origin: (+-0.1934, +-0.0465, 0).
HIP_OFFSET_X = 0.1934
HIP_OFFSET_Y = 0.0465
#: Thigh joint lateral offset from the hip joint (y, +-0.0955).
THIGH_OFFSET_Y = 0.0955
#: Thigh (thigh joint -> calf joint) and calf (calf joint -> foot centre) lengths.
THIGH_LENGTH = 0.213
CALF_LENGTH = 0.213
#: Foot collision sphere radius [MJCF].
FOOT_RADIUS = 0.022

#: Hip joint positions in the base frame, shape (4, 3), leg order.
HIP_POSITIONS_BASE = np.stack(
    [LEG_FORE_SIGN * HIP_OFFSET_X, LEG_SIDE_SIGN * HIP_OFFSET_Y, np.zeros(4)], axis=1
)

# --- Joint limits, rad, motor order [MJCF] ---
_HIP_RANGE = (-1.0472, 1.0472)
_FRONT_THIGH_RANGE = (-1.5708, 3.4907)
_REAR_THIGH_RANGE = (-0.5236, 4.5379)
_CALF_RANGE = (-2.7227, -0.83776)
JOINT_LOWER_LIMITS = np.array(
    [
        lim[0]
        for leg in LEG_NAMES
        for lim in (
            _HIP_RANGE,
            _FRONT_THIGH_RANGE if leg.startswith("F") else _REAR_THIGH_RANGE,
            _CALF_RANGE,
        )
    ]
)
JOINT_UPPER_LIMITS = np.array(
    [
        lim[1]
        for leg in LEG_NAMES
        for lim in (
            _HIP_RANGE,
            _FRONT_THIGH_RANGE if leg.startswith("F") else _REAR_THIGH_RANGE,
            _CALF_RANGE,
        )
    ]
)

# --- Motor torque limits, N m [MJCF actuator forcerange] ---
#: Hip and thigh 23.7 N m; calf 45.43 N m [MJCF] (the URDF says 35.55 N m; we use
#: the MJCF value because the simulation model is MJCF).
HIP_TORQUE_LIMIT = 23.7
THIGH_TORQUE_LIMIT = 23.7
CALF_TORQUE_LIMIT = 45.43
TORQUE_LIMITS = np.tile([HIP_TORQUE_LIMIT, THIGH_TORQUE_LIMIT, CALF_TORQUE_LIMIT], NUM_LEGS)
#: Joint velocity limit used to validate commands, rad/s [URDF: 30.1 rad/s].
JOINT_VELOCITY_LIMIT = 30.1
#: Viscous damping of every joint (motor + gearbox), N m s/rad [MJCF joint damping 2].
#: At a 10 rad/s swing this is 20 N m against the motion: comparable to the motors'
#: torque limits, so controllers that plan joint motions compensate it.
JOINT_DAMPING = 2.0
#: The same damping as Unitree's own MJCF of the Go2 gives it (unitree_mujoco
#: ``unitree_robots/go2/go2.xml``: joint damping 0.1), N m s/rad: the best figure at hand
#: for a real Go2 (MuJoCo Menagerie's 2, above, is a modelling choice). The LLC's damping
#: compensation must match the robot it drives: compensating 2 where there is 0.1 made
#: mpc_pd fall at the first steps (docs/robot.md).
ROBOT_JOINT_DAMPING = 0.1
#: Dry (Coulomb) friction of every joint, N m [MJCF joint frictionloss 0.2].
JOINT_FRICTION_LOSS = 0.2

# --- Default standing pose, rad, motor order ---
#: Hip 0, thigh 0.8, calf -1.5 for every leg (thigh/calf as the front legs of
#: [RLGYM]; symmetric so that the MPC's nominal stance is symmetric).  Base
#: height at this pose on flat ground: 0.213 (cos 0.8 + cos 0.7) + 0.022 = 0.333 m.
DEFAULT_JOINT_POSITIONS = np.tile([0.0, 0.8, -1.5], NUM_LEGS)
#: Lying pose (robot folded on the ground), used as the start of stand-up.
LYING_JOINT_POSITIONS = np.tile([0.0, 1.25, -2.7], NUM_LEGS)

# --- Low-level controller gains (paper: Kp = 28 I, Kd = 1 I) ---
LLC_KP = 28.0
LLC_KD = 1.0
#: Maximum kp / kd a LowCmd may carry (validation; Go2 SDK docs use kp <= ~100).
MAX_MOTOR_KP = 500.0
MAX_MOTOR_KD = 50.0

#: Standard gravity, m/s^2.
GRAVITY = 9.81

#: Control tick of LowState / LowCmd / estimator / MPC, seconds (500 Hz).
CONTROL_DT = 0.002
#: Policy period, seconds (50 Hz).
POLICY_DT = 0.02


def joint_index(leg: int, joint: int) -> int:
    """Index into a motor-order array of joint ``joint`` (0 hip, 1 thigh, 2 calf) of leg ``leg``."""
    if not 0 <= leg < NUM_LEGS or not 0 <= joint < 3:
        raise ValueError(f"leg must be in [0, 4) and joint in [0, 3), got {leg}, {joint}")
    return 3 * leg + joint
