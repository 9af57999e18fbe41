"""Exception hierarchy of the CCMPC package.

Everything the package raises on purpose derives from ``CcmpcError``.  Note that
``CcmpcController.step`` never raises: run-time failures become a status code in
its output (``controller.MpcStatus``); exceptions are for construction-time
problems (bad configuration, bad robot parameters, QP set-up) and for the offline
tools (dataset files).
"""

from __future__ import annotations


class CcmpcError(Exception):
    """Base class of every error raised by ``ccmpc_node``."""


class CcmpcConfigError(CcmpcError, ValueError):
    """A configuration value is invalid (raised from the dataclasses' ``__post_init__``).

    Derives from ``ValueError`` so that ``go2_common.config.config_from_dict``
    reports it as a ``ConfigError`` with the offending class name.
    """


class RobotModelError(CcmpcError, ValueError):
    """Robot parameters (mass, inertia, CoM) or the kinematics model are unusable."""


class QpSetupError(CcmpcError):
    """The QP could not be set up (OSQP refused the problem data)."""


class QpUpdateError(CcmpcError):
    """In-place QP data update failed (wrong sizes or non-finite data)."""


class DatasetError(CcmpcError):
    """A reference dataset file is missing, malformed or of an unknown schema."""
