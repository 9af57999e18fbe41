"""Go2 state estimator + low-level controller (the paper's 500 Hz main control thread).

ROS-free core (unit-testable, no rclpy import anywhere in this package except
``node.py``):

* ``config``        typed configuration dataclasses (YAML ``ros__parameters``).
* ``contact``       contact probability from the MPC schedule and foot forces.
* ``kalman``        the 18-state linear Kalman filter of the MIT Mini Cheetah, on
                    ``filterpy.kalman.KalmanFilter``.
* ``estimator``     ``StateEstimator``: leg kinematics + IMU orientation + Kalman filter ->
                    ``EstimatorOutput`` (a ``go2_common.types.EstimatedStateData``).
* ``llc``           ``LowLevelController``: per-motor command for each controller variant.
* ``safety``        ``SafetyStateMachine``: passive -> stand up -> hold -> locomotion,
                    damping on faults; input validation.
* ``core``          ``ControlCore``: estimator + safety + LLC, what the node calls.

Inputs and outputs are the shared records of ``go2_common.types`` (``LowStateData``,
``MpcOutputData``, ``PolicyActionData`` in; ``EstimatedStateData``, ``MotorCommand``
out); rotations come from ``go2_common.rotations``, leg kinematics from
``go2_common.leg_kinematics``.

Importing this package has no side effects (no config is read, nothing starts).
"""
