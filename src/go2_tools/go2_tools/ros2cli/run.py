"""``ros2 run PACKAGE EXECUTABLE [args]``: ``<prefix>/lib/<package>/<executable>``."""

from __future__ import annotations

import argparse
import os
import shlex
import sys

from .. import interfaces
from ._common import CliError
from .pkg import package_executables


def add_parser(subparsers) -> None:
    p = subparsers.add_parser("run", help="Run a package specific executable",
                              description="Run a package specific executable")
    p.add_argument("--prefix", metavar="PREFIX",
                   help="Prefix command, which should go before the executable. Command must "
                        "be wrapped in quotes if it contains spaces (e.g. --prefix 'gdb -ex run "
                        "--args')")
    p.add_argument("package_name", help="Name of the ROS package")
    p.add_argument("executable_name", help="Name of the executable")
    p.add_argument("argv", nargs=argparse.REMAINDER,
                   help="Pass arbitrary arguments to the executable")
    p.set_defaults(func=cmd_run)


def find_executable(package: str, executable: str):
    """Path of the executable, or CliError saying what exists."""
    try:
        interfaces.package_prefix(package)
    except interfaces.InterfaceError as exc:
        known = list(interfaces.packages())
        raise CliError(f"{exc}\nPackages with executables: "
                       + (", ".join(p for p in known if package_executables(p)) or "none"))\
            from None
    candidates = package_executables(package)
    for path in candidates:
        if path.name == executable:
            return path
    listing = ", ".join(p.name for p in candidates) or "none"
    raise CliError(f"No executable found: '{executable}' is not an executable of package "
                   f"'{package}' (looked in <prefix>/lib/{package}/ of "
                   f"{interfaces.package_prefix(package)}); its executables: {listing}")


def cmd_run(args) -> int:
    path = find_executable(args.package_name, args.executable_name)
    argv = list(args.argv)
    if argv[:1] == ["--"]:
        argv = argv[1:]
    command = (shlex.split(args.prefix) if args.prefix else []) + [str(path)] + argv
    sys.stdout.flush()
    sys.stderr.flush()
    try:
        os.execvp(command[0], command)  # the executable replaces this process (signals, exit code)
    except OSError as exc:
        raise CliError(f"could not run {shlex.join(command)}: {exc}") from None
    return 0  # not reached
