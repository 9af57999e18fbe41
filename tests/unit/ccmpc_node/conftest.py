"""Shared fixtures of the CCMPC unit tests (ROS-free)."""

from __future__ import annotations

import numpy as np
import pytest

from ccmpc_node.config import CcmpcConfig, RobotParams

#: Explicit test robot (numbers chosen here, close to the Go2's): the tests do not
#: depend on the MJCF; ``test_controller`` checks the pinocchio path separately.
TEST_MASS = 15.0
TEST_INERTIA = np.diag([0.19, 0.50, 0.53])


@pytest.fixture
def robot() -> RobotParams:
    return RobotParams(mass=TEST_MASS, inertia_body=TEST_INERTIA, com_offset_base=np.zeros(3))


@pytest.fixture
def config() -> CcmpcConfig:
    return CcmpcConfig()
