"""Chance-constrained convex MPC (CCMPC) for the Go2: ROS-free core.

Modules (no rclpy anywhere; ``node.py`` is the only ROS module of the package):

* ``config``      typed configuration dataclasses (``CcmpcConfig``) and robot parameters
* ``gait``        trot gait scheduler (contact sequence, phase time left)
* ``footholds``   Raibert foothold heuristic and swing-foot trajectory
* ``rotations``   quaternion / roll-pitch-yaw helpers
* ``srbd``        single-rigid-body dynamics: linearisation, discretisation, simulation
* ``constraints`` friction-pyramid / unilateral rows and their bounds
* ``chance``      covariance propagation and chance-constraint tightening
* ``qp``          OSQP wrapper (fixed sparsity, in-place updates) and the MPC QP layout
* ``controller``  ``CcmpcController``: state in -> GRFs, feed-forward torques, references
* ``dataset``     offline reference dataset over the command grid + loader
* ``errors``      exception hierarchy

Importing the package has no side effects; import the modules you need.
"""

__all__ = [
    "chance",
    "config",
    "constraints",
    "controller",
    "dataset",
    "errors",
    "footholds",
    "gait",
    "qp",
    "rotations",
    "srbd",
]
