"""The stack's name rules against rclpy itself: which parameter-file keys a namespaced
node takes (go2_common.config.node_key_matches), and where its relative topic names end
up under a namespace and remaps (go2_common.names.resolve)."""

import pytest

rclpy = pytest.importorskip("rclpy")

from go2_common import names  # noqa: E402
from go2_common.config import node_key_matches  # noqa: E402

KEYS = ("ccmpc", "/ccmpc", "/**/ccmpc", "/*/ccmpc", "/go2/ccmpc", "/**", "/go3/ccmpc")


def _node(args: list[str], name: str, namespace: str):
    context = rclpy.Context()
    rclpy.init(args=["test", "--ros-args", *args], context=context)
    node = rclpy.create_node(name, namespace=namespace, context=context,
                             automatically_declare_parameters_from_overrides=True)
    return context, node


@pytest.mark.parametrize("namespace", ["/", "/go2", "/a/b"])
def test_rcl_applies_exactly_the_keys_node_key_matches_accepts(tmp_path, namespace):
    path = tmp_path / "params.yaml"
    path.write_text("".join(f"{key}:\n  ros__parameters:\n    key_{i}: {i}\n" for i, key in enumerate(KEYS)))
    context, node = _node(["--params-file", str(path)], "ccmpc", namespace)
    try:
        fqn = node.get_fully_qualified_name()
        taken = {key for i, key in enumerate(KEYS) if node.has_parameter(f"key_{i}")}
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    assert taken == {key for key in KEYS if node_key_matches(key, fqn)}
    assert taken  # at least the wildcards


@pytest.mark.parametrize("namespace, remaps", [
    ("/go2", {}), ("/go2", names.ROBOT_REMAPS), ("/", {}), ("/x/y", {"ccmpc/output": "/mpc"}),
])
def test_topic_names_resolve_as_rclpy_resolves_them(namespace, remaps):
    args = [a for source, target in remaps.items() for a in ("-r", f"{source}:={target}")]
    context, node = _node(args, "state_estimator", namespace)
    try:
        for name in (names.LOWCMD, names.LOWSTATE, names.MPC_OUTPUT, names.CMD_VEL, names.TF,
                     names.JOINT_STATES, names.ROBOT_DESCRIPTION, names.GROUND_TRUTH):
            assert node.resolve_topic_name(name) == names.resolve(name, namespace, remaps), name
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
