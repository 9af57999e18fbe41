"""``ros2 service``: list, type, call (as ros2cli's, over the graph and an rclpy client)."""

from __future__ import annotations

import time

from .. import interfaces
from ..msg_format import FieldError, parse_yaml_values, set_message_fields
from ._common import (CliError, absolute_topic, add_graph_arguments, print_flush, ros_node, spin_until,
                      wait_for_graph)


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("service", help="Various service related sub-commands",
                                   description="Various service related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True

    p = verbs.add_parser("list", help="Output a list of available services")
    p.add_argument("-t", "--show-types", action="store_true", help="Additionally show the service type")
    p.add_argument("-a", "--include-hidden-services", action="store_true",
                   help="Consider hidden services as well (parameter services included)")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_list)

    p = verbs.add_parser("type", help="Output a service's type")
    p.add_argument("service_name", help="Name of the ROS service to get type (e.g. '/talker/damp')")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_type)

    p = verbs.add_parser("call", help="Call a service")
    p.add_argument("service_name", help="Name of the ROS service to call to (e.g. '/add_two_ints')")
    p.add_argument("service_type", help="Type of the ROS service (e.g. 'std_srvs/srv/Empty')")
    p.add_argument("values", nargs="?", default="{}",
                   help="Values to fill the service request with in YAML format (e.g. '{a: 1, b: 2}'), "
                        "otherwise the service request will be published with default values")
    p.add_argument("-r", "--rate", type=float, default=None,
                   help="Repeat the call at a specific rate in Hz")
    p.add_argument("--timeout", type=float, default=10.0,
                   help="Wait up to this long for the service and for its answer (s)")
    p.set_defaults(func=cmd_call)


#: The services every node has (parameters, type description): hidden unless -a.
_PARAMETER_SERVICE_SUFFIXES = ("/describe_parameters", "/get_parameter_types", "/get_parameters",
                               "/list_parameters", "/set_parameters", "/set_parameters_atomically",
                               "/get_type_description")


def _visible(name: str, include_hidden: bool) -> bool:
    if include_hidden:
        return True
    if any(part.startswith("_") for part in name.split("/") if part):
        return False
    return not name.endswith(_PARAMETER_SERVICE_SUFFIXES)


def _services(node, spin_time: float) -> list[tuple[str, list[str]]]:
    wait_for_graph(node, spin_time, lambda: sorted(node.get_service_names_and_types()))
    return sorted(node.get_service_names_and_types())


def cmd_list(args) -> int:
    with ros_node() as node:
        for name, types in _services(node, args.spin_time):
            if _visible(name, args.include_hidden_services):
                print_flush(f"{name} [{', '.join(types)}]" if args.show_types else name)
    return 0


def cmd_type(args) -> int:
    service = absolute_topic(args.service_name)
    with ros_node() as node:
        types = dict(_services(node, args.spin_time)).get(service)
    if not types:
        raise CliError(f"Service not found: {service}")
    for type_name in types:
        print_flush(type_name)
    return 0


def cmd_call(args) -> int:
    service = absolute_topic(args.service_name)
    try:
        type_name = interfaces.normalize_type(args.service_type, "srv")
        srv = interfaces.message_class(type_name)
        values = parse_yaml_values(args.values)
    except (interfaces.InterfaceError, FieldError) as exc:
        raise CliError(str(exc)) from None
    if not hasattr(srv, "Request"):
        raise CliError(f"'{type_name}' is not a service type")
    if args.rate is not None and args.rate <= 0:
        raise CliError("--rate must be positive")
    request = srv.Request()
    try:
        set_message_fields(request, values)
    except FieldError as exc:
        raise CliError(f"Failed to populate field: {exc}") from None
    with ros_node("ros2cli_service_call") as node:
        client = node.create_client(srv, service)
        if not client.wait_for_service(timeout_sec=args.timeout):
            raise CliError(f"Service {service} of type {type_name} not available within {args.timeout:g} s")
        while True:
            print_flush(f"requester: making request: {request!r}\n")
            future = client.call_async(request)
            if not spin_until(node, future.done, args.timeout):
                raise CliError(f"No answer from {service} within {args.timeout:g} s")
            print_flush(f"response:\n{future.result()!r}\n")
            if args.rate is None:
                return 0
            time.sleep(1.0 / args.rate)
