"""go2_common.names: how the stack's relative names resolve (ROS's rules, worked by hand;
tests/nodes/test_namespaces.py checks the same cases against rclpy)."""

import pytest

from go2_common import names


@pytest.mark.parametrize("given, expected", [("/go2", "/go2"), ("go2/", "/go2"), ("/", "/"), ("", "/"),
                                             ("/a/b_2", "/a/b_2")])
def test_namespaces_are_normalized(given, expected):
    assert names.normalize_namespace(given) == expected


@pytest.mark.parametrize("bad", ["/go-2", "/2go", "/a//b", "/ä"])
def test_a_namespace_ros_refuses_is_an_error(bad):
    with pytest.raises(ValueError, match="invalid ROS namespace"):
        names.normalize_namespace(bad)


def test_relative_names_resolve_in_the_namespace_and_absolute_ones_stay():
    assert names.qualified(names.LOWCMD) == "/go2/lowcmd"
    assert names.qualified(names.MPC_OUTPUT, "/") == "/ccmpc/output"
    assert names.qualified(names.TF, "/go2") == "/tf"
    assert names.qualified(names.JOINT_STATES, "/go2") == "/joint_states"


def test_the_robot_remaps_put_the_low_level_pair_on_the_go2s_names():
    assert names.resolve(names.LOWSTATE, "/go2", names.ROBOT_REMAPS) == "/lowstate"
    assert names.resolve(names.LOWCMD, "/go2", names.ROBOT_REMAPS) == "/lowcmd"
    assert names.resolve(names.STATE_ESTIMATE, "/go2", names.ROBOT_REMAPS) == "/go2/state_estimate"
    # An absolute source matches the name it resolves to.
    assert names.resolve(names.LOWCMD, "/go2", {"/go2/lowcmd": "raw"}) == "/go2/raw"


def test_a_recordings_topics_are_found_in_its_namespace():
    bag = {"/go2/sim/ground_truth", "/go2/lowstate", "/go2/policy/input/lowstate", "/tf"}
    assert names.recorded_namespace(bag) == "/go2"
    assert names.recorded_topic(bag, names.LOWSTATE) == "/go2/lowstate"
    legacy = {"/sim/ground_truth", "/lowstate", "/ccmpc/output"}
    assert names.recorded_namespace(legacy) == "/"
    assert names.recorded_topic(legacy, names.LOWSTATE) == "/lowstate"
    robot = {"/go2/ccmpc/output", "/lowstate", "/go2/odom"}
    assert names.recorded_topic(robot, names.LOWSTATE) == "/lowstate"
    assert names.recorded_topic(robot, names.ODOM) == "/go2/odom"
    assert names.recorded_topic({"/other"}, names.GROUND_TRUTH) == "/go2/sim/ground_truth"
    assert names.recorded_topic(bag, "/tf") == "/tf"
