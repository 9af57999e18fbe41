"""Fixtures of the policy_node unit tests (ROS-free): a synthetic reference dataset, small envs."""

from __future__ import annotations

import pytest

from policy_node.reference import ReferenceTable, synthetic_reference_arrays


@pytest.fixture(scope="session")
def reference() -> ReferenceTable:
    """A small trot reference in the dataset schema (36 commands x 20 steps), no MPC needed."""
    return ReferenceTable.from_arrays(synthetic_reference_arrays())


@pytest.fixture
def make_env(reference):
    from policy_node.env import EnvConfig, Go2TrackingEnv

    envs = []

    def factory(method="ours", num_envs=4, seed=0, **kw):
        env = Go2TrackingEnv(EnvConfig(method=method, num_envs=num_envs, seed=seed, **kw), reference)
        envs.append(env)
        return env

    yield factory
    for env in envs:
        env.close()
