"""``ros2 param``: list, get, set, describe, dump (through the node's parameter services, as ros2cli)."""

from __future__ import annotations

from ._common import CliError, print_flush, ros_node

#: rcl_interfaces/ParameterType values -> (the word ros2cli prints, the value field).
_TYPES = {1: ("Boolean", "bool_value"), 2: ("Integer", "integer_value"), 3: ("Double", "double_value"),
          4: ("String", "string_value"), 5: ("Byte values", "byte_array_value"),
          6: ("Boolean values", "bool_array_value"), 7: ("Integer values", "integer_array_value"),
          8: ("Double values", "double_array_value"), 9: ("String values", "string_array_value")}


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("param", help="Various param related sub-commands",
                                   description="Various param related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True
    for name, help_text, extra in (("list", "Output a list of available parameters", ()),
                                   ("get", "Get parameter", ("parameter_name",)),
                                   ("set", "Set parameter", ("parameter_name", "value")),
                                   ("describe", "Show descriptive information about declared parameters",
                                    ("parameter_name",)),
                                   ("dump", "Show all of the parameters of a node in a YAML file format", ())):
        p = verbs.add_parser(name, help=help_text)
        p.add_argument("node_name", help="Name of the ROS node")
        for arg in extra:
            p.add_argument(arg, help="YAML value, as ros2cli parses it" if arg == "value" else "Name of the parameter")
        p.add_argument("--timeout", type=float, default=15.0,
                       help="Wait up to this long for the node's parameter services and answers (s)")
        p.set_defaults(func=globals()[f"cmd_{name}"])


def _value(parameter_value):
    """The Python value of an rcl_interfaces/ParameterValue (None when not set)."""
    kind = _TYPES.get(parameter_value.type)
    if kind is None:
        return None
    value = getattr(parameter_value, kind[1])
    return list(value) if kind[0].endswith("values") else value


def _client(node, args):
    from rclpy.parameter_client import AsyncParameterClient  # noqa: PLC0415

    remote = args.node_name if args.node_name.startswith("/") else "/" + args.node_name
    client = AsyncParameterClient(node, remote)
    if not client.wait_for_services(timeout_sec=args.timeout):
        raise CliError(f"Node not found: {remote} (no parameter services within {args.timeout:g} s)")
    return client, remote


def _wait(node, future, timeout: float):
    import rclpy  # noqa: PLC0415

    rclpy.spin_until_future_complete(node, future, timeout_sec=timeout)
    if not future.done():
        raise CliError("the node did not answer in time")
    return future.result()


def _names(node, client, timeout: float) -> list[str]:
    return sorted(_wait(node, client.list_parameters(), timeout).result.names)


def cmd_list(args) -> int:
    with ros_node() as node:
        client, _ = _client(node, args)
        for name in _names(node, client, args.timeout):
            print(f"  {name}")
    return 0


def _query_one(args, request: str, field: str):
    """The node's answer about ``args.parameter_name`` to its parameter service ``request``
    (``get_parameters``: a ParameterValue, ``describe_parameters``: a ParameterDescriptor);
    CliError when the node has no such parameter."""
    with ros_node() as node:
        client, remote = _client(node, args)
        answer = getattr(_wait(node, getattr(client, request)([args.parameter_name]), args.timeout), field)
    if not answer or answer[0].type == 0:
        raise CliError(f"Parameter not set: {args.parameter_name} (node {remote})")
    return answer[0]


def cmd_get(args) -> int:
    value = _query_one(args, "get_parameters", "values")
    print_flush(f"{_TYPES[value.type][0]} value is: {_value(value)}")
    return 0


def cmd_set(args) -> int:
    import yaml  # noqa: PLC0415
    from rclpy.parameter import Parameter  # noqa: PLC0415

    try:
        value = yaml.safe_load(args.value)
    except yaml.YAMLError as exc:
        raise CliError(f"cannot parse the value {args.value!r}: {exc}") from None
    if isinstance(value, list) and value and all(isinstance(v, (int, float)) for v in value) \
            and any(isinstance(v, float) for v in value):
        value = [float(v) for v in value]  # [0.5, 0, 0] is a double array, as ros2cli makes it
    with ros_node() as node:
        client, _ = _client(node, args)
        results = _wait(node, client.set_parameters([Parameter(args.parameter_name, value=value)]),
                        args.timeout).results
    if results and results[0].successful:
        print_flush("Set parameter successful")
        return 0
    reason = results[0].reason if results else "no answer"
    print_flush(f"Setting parameter failed: {reason}")
    return 1


#: rcl_interfaces/ParameterType -> the name ros2cli's ``param describe`` prints.
_TYPE_NAMES = {1: "boolean", 2: "integer", 3: "double", 4: "string", 5: "byte array",
               6: "boolean array", 7: "integer array", 8: "double array", 9: "string array"}


def cmd_describe(args) -> int:
    d = _query_one(args, "describe_parameters", "descriptors")
    lines = [f"Parameter name: {d.name}", f"  Type: {_TYPE_NAMES.get(d.type, d.type)}"]
    if d.description:
        lines.append(f"  Description: {d.description}")
    lines.append("  Constraints:")
    if d.read_only:
        lines.append("    Read only: true")
    for r in list(d.floating_point_range) + list(d.integer_range):
        lines += [f"    Min value: {r.from_value}", f"    Max value: {r.to_value}"]
        if r.step:
            lines.append(f"    Step: {r.step}")
    if d.additional_constraints:
        lines.append(f"    Additional constraints: {d.additional_constraints}")
    print_flush("\n".join(lines))
    return 0


def cmd_dump(args) -> int:
    import yaml  # noqa: PLC0415

    with ros_node() as node:
        client, remote = _client(node, args)
        names = _names(node, client, args.timeout)
        values = _wait(node, client.get_parameters(names), args.timeout).values
    tree: dict = {}
    for name, value in zip(names, values):
        *path, leaf = name.split(".")
        branch = tree
        for part in path:
            branch = branch.setdefault(part, {})
        branch[leaf] = _value(value)
    print_flush(yaml.safe_dump({remote: {"ros__parameters": tree}}, sort_keys=True, default_flow_style=None))
    return 0
