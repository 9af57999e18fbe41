"""``ros2 node``: list, info."""

from __future__ import annotations

from ._common import CliError, add_graph_arguments, print_flush, ros_node, wait_for_graph


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("node", help="Various node related sub-commands",
                                   description="Various node related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True

    p = verbs.add_parser("list", help="Output a list of available nodes")
    p.add_argument("-a", "--all", action="store_true",
                   help="Display all nodes even hidden ones")
    p.add_argument("-c", "--count-nodes", action="store_true",
                   help="Only display the number of nodes discovered")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_list)

    p = verbs.add_parser("info", help="Output information about a node")
    p.add_argument("node_name", help="Fully qualified node name to request information with")
    p.add_argument("--include-hidden", action="store_true", help="Display hidden topics")
    add_graph_arguments(p)
    p.set_defaults(func=cmd_info)


def _full_name(name: str, namespace: str) -> str:
    return (namespace.rstrip("/") + "/" + name) if namespace != "/" else "/" + name


def _is_hidden_node(full_name: str) -> bool:
    return full_name.rsplit("/", 1)[-1].startswith("_")


def discovered_nodes(node, spin_time: float, include_hidden: bool) -> list[str]:
    wait_for_graph(node, spin_time)
    own = _full_name(node.get_name(), node.get_namespace())
    names = {_full_name(n, ns) for n, ns in node.get_node_names_and_namespaces()}
    names.discard(own)
    return sorted(n for n in names if include_hidden or not _is_hidden_node(n))


def cmd_list(args) -> int:
    with ros_node() as node:
        names = discovered_nodes(node, args.spin_time, args.all)
    if args.count_nodes:
        print_flush(len(names))
    else:
        for name in names:
            print(name)
    return 0


def cmd_info(args) -> int:
    from ..bag_recorder import is_hidden

    wanted = args.node_name if args.node_name.startswith("/") else "/" + args.node_name
    with ros_node() as node:
        names = discovered_nodes(node, args.spin_time, True)
        if wanted not in names:
            raise CliError(f"Unable to find node '{wanted}'"
                           + (f"; known nodes: {', '.join(names)}" if names else ""))
        namespace, _, name = wanted.rpartition("/")
        namespace = namespace or "/"

        def visible(items):
            return sorted((t, types) for t, types in items
                          if args.include_hidden or not is_hidden(t))

        sections = [
            ("Subscribers", visible(node.get_subscriber_names_and_types_by_node(name, namespace))),
            ("Publishers", visible(node.get_publisher_names_and_types_by_node(name, namespace))),
            ("Service Servers", visible(node.get_service_names_and_types_by_node(name, namespace))),
            ("Service Clients", visible(node.get_client_names_and_types_by_node(name, namespace))),
        ]
    lines = [wanted]
    for title, items in sections:
        lines.append(f"  {title}:")
        lines += [f"    {topic}: {', '.join(types)}" for topic, types in items]
    lines += ["  Action Servers:", "  Action Clients:"]
    print_flush("\n".join(lines))
    return 0
