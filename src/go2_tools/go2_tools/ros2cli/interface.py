"""``ros2 interface``: show, list, package, packages (the installed .msg/.srv/.action files)."""

from __future__ import annotations

import re

from .. import interfaces
from ._common import CliError

def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("interface", help="Show information about ROS interfaces",
                                   description="Show information about ROS interfaces")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True
    p = verbs.add_parser("show", help="Output the interface definition")
    p.add_argument("type", help="Show an interface definition (e.g. 'go2_msgs/msg/LowState')")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--all-comments", action="store_true",
                       help="Show all comments, including for nested interface definitions")
    group.add_argument("--no-comments", action="store_true", help="Show no comments or whitespace")
    p.set_defaults(func=cmd_show)
    p = verbs.add_parser("list", help="List all interface types available")
    p.add_argument("-m", "--only-msgs", action="store_true", help="Print out only the messages")
    p.add_argument("-s", "--only-srvs", action="store_true", help="Print out only the services")
    p.add_argument("-a", "--only-actions", action="store_true", help="Print out only the actions")
    p.set_defaults(func=cmd_list)
    p = verbs.add_parser("package", help="Output a list of available interface types within "
                                         "one package")
    p.add_argument("package_name")
    p.set_defaults(func=cmd_package)
    p = verbs.add_parser("packages", help="Output a list of packages that provide interfaces")
    p.add_argument("-m", "--only-msgs", action="store_true")
    p.add_argument("-s", "--only-srvs", action="store_true")
    p.add_argument("-a", "--only-actions", action="store_true")
    p.set_defaults(func=cmd_packages)


def _strip(line: str) -> str:
    return line.split("#", 1)[0].rstrip()


def _nested_type(line: str, package: str) -> str | None:
    """The message type of a field line (``pkg/Name``), None for primitives/constants/other."""
    tokens = _strip(line).split()
    if len(tokens) < 2 or tokens[0] == "---":
        return None
    base = tokens[0].split("[", 1)[0]
    if base in interfaces.PRIMITIVE_TYPES or base.split("<=", 1)[0] in ("string", "wstring"):
        return None
    if not re.fullmatch(r"[a-zA-Z][a-zA-Z0-9_]*(/[a-zA-Z][a-zA-Z0-9_]*){0,2}", base):
        return None
    return base if "/" in base else f"{package}/{base}"


def render_definition(type_name: str, *, all_comments: bool = False,
                      no_comments: bool = False) -> str:
    """ros2cli's ``interface show`` text: nested message types expanded, tab-indented."""
    full = interfaces.normalize_type(type_name)
    package = full.split("/")[0]
    text = interfaces.interface_file(full).read_text()
    out: list[str] = []

    def expand(nested: str, depth: int) -> None:
        nested_package = nested.split("/")[0]
        nested_text = interfaces.interface_file(interfaces.normalize_type(nested)).read_text()
        for line in nested_text.splitlines():
            shown = line.rstrip() if all_comments and not no_comments else _strip(line)
            if not shown.strip():
                continue
            out.append("\t" * depth + shown.strip())
            inner = _nested_type(line, nested_package)
            if inner and depth < 20:
                expand(inner, depth + 1)

    for line in text.splitlines():
        shown = _strip(line) if no_comments else line.rstrip()
        if no_comments and not shown.strip():
            continue
        out.append(shown)
        nested = _nested_type(line, package)
        if nested:
            try:
                expand(nested, 1)
            except interfaces.InterfaceError:
                pass
    return "\n".join(out)


def cmd_show(args) -> int:
    try:
        print(render_definition(args.type, all_comments=args.all_comments,
                                no_comments=args.no_comments), flush=True)
    except interfaces.InterfaceError as exc:
        raise CliError(str(exc)) from None
    return 0


def _kinds(args) -> set[str]:
    kinds = {k for k, flag in (("msg", args.only_msgs), ("srv", args.only_srvs),
                               ("action", args.only_actions)) if flag}
    return kinds or {"msg", "srv", "action"}


def cmd_list(args) -> int:
    kinds = _kinds(args)
    everything = [name for names in interfaces.all_interfaces().values() for name in names]
    for kind, title in (("msg", "Messages"), ("srv", "Services"), ("action", "Actions")):
        if kind not in kinds:
            continue
        print(f"{title}:")
        for name in everything:
            if name.split("/")[1] == kind:
                print(f"    {name}")
    return 0


def cmd_package(args) -> int:
    try:
        names = interfaces.package_interfaces(args.package_name)
    except interfaces.InterfaceError as exc:
        raise CliError(str(exc)) from None
    if not names:
        raise CliError(f"Unknown package '{args.package_name}' (no interfaces)")
    for name in names:
        print(name)
    return 0


def cmd_packages(args) -> int:
    kinds = _kinds(args)
    for package, names in interfaces.all_interfaces().items():
        if any(n.split("/")[1] in kinds for n in names):
            print(package)
    return 0
