"""``ros2 pkg``: list, prefix, executables (the ament index over AMENT_PREFIX_PATH)."""

from __future__ import annotations

import os
from pathlib import Path

from .. import interfaces
from ._common import CliError, print_flush


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser("pkg", help="Various package related sub-commands",
                                   description="Various package related sub-commands")
    verbs = parser.add_subparsers(dest="verb", metavar="Commands")
    verbs.required = True
    p = verbs.add_parser("list", help="Output a list of available packages")
    p.set_defaults(func=cmd_list)
    p = verbs.add_parser("prefix", help="Output the prefix path of a package")
    p.add_argument("package_name")
    p.add_argument("--share", action="store_true",
                   help="Show share directory for the package")
    p.set_defaults(func=cmd_prefix)
    p = verbs.add_parser("executables", help="Output a list of package specific executables")
    p.add_argument("package_name", nargs="?")
    p.add_argument("--full-path", action="store_true", help="Show the full path of each executable")
    p.set_defaults(func=cmd_executables)


def package_executables(package: str) -> list[Path]:
    """Executables in ``<prefix>/lib/<package>/`` of the package's prefix (ament layout)."""
    prefix = interfaces.package_prefix(package)
    directory = prefix / "lib" / package
    if not directory.is_dir():
        return []
    return sorted(p for p in directory.iterdir()
                  if p.is_file() and os.access(p, os.X_OK) and not p.name.startswith("."))


def _lookup(package: str):
    try:
        return interfaces.package_prefix(package)
    except interfaces.InterfaceError as exc:
        raise CliError(str(exc)) from None


def cmd_list(args) -> int:
    for name in interfaces.packages():
        print(name)
    return 0


def cmd_prefix(args) -> int:
    prefix = _lookup(args.package_name)
    print_flush(prefix / "share" / args.package_name if args.share else prefix)
    return 0


def cmd_executables(args) -> int:
    names = [args.package_name] if args.package_name else list(interfaces.packages())
    for package in names:
        _lookup(package)
        for exe in package_executables(package):
            print(exe if args.full_path else f"{package} {exe.name}")
    return 0
