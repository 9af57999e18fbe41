"""``ros2`` command dispatcher: ``ros2 <command> <verb> [args]``.

Implements, with ros2cli's flags, the subset of ros2cli this project relies on (the
PyPI ROS wheels have no ros2cli): ``topic`` (list, info, type, find, echo, hz, pub),
``node`` (list, info), ``param`` (list, get, set, dump), ``run``, ``pkg`` (list, prefix, executables), ``interface``
(show, list, package, packages) and ``bag`` (record, info, play, reindex).

When a real ros2cli is importable (a native ROS 2 install), that one runs instead;
``GO2_ROS2CLI=builtin`` forces this implementation.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
from pathlib import Path

from . import bag, interface, node, param, pkg, run, service, topic
from ._common import CliError, teardown_hung

COMMANDS = (bag, interface, node, param, pkg, run, service, topic)
FORCE_BUILTIN = "GO2_ROS2CLI"
_MARKER = b"go2_tools.ros2cli"


def real_ros2cli_command(argv: list[str]) -> list[str] | None:
    """The command line of a real ros2cli for ``argv``, or None to use this one."""
    if os.environ.get(FORCE_BUILTIN, "").lower() == "builtin":
        return None
    try:
        if importlib.util.find_spec("ros2cli") is None:
            return None
    except (ImportError, ValueError):
        return None
    for directory in os.environ.get("PATH", "").split(os.pathsep):
        candidate = Path(directory or ".") / "ros2"
        if not (candidate.is_file() and os.access(candidate, os.X_OK)):
            continue
        try:
            head = candidate.read_bytes()[:4096]
        except OSError:
            continue
        if _MARKER in head or b"scripts/ros2.py" in head:
            continue  # this project's wrapper (bin/ros2)
        return [str(candidate), *argv]
    return [sys.executable, "-c", "import sys; from ros2cli.cli import main; sys.exit(main())",
            *argv]


def _raise_interrupt(signum, _frame):
    raise KeyboardInterrupt


def _install_signal_handlers() -> None:
    """SIGINT and SIGTERM end a command cleanly (KeyboardInterrupt), as ros2cli does.

    Set explicitly: a process started in the background by a non-interactive shell
    inherits an *ignored* SIGINT, and `kill -INT` would then do nothing.
    (``bag record`` installs its own flag-setting handlers while recording.)
    """
    import signal

    signal.signal(signal.SIGINT, _raise_interrupt)
    signal.signal(signal.SIGTERM, _raise_interrupt)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="ros2",
        description="ros2 is an extensible command-line tool for ROS 2 (go2_tools "
                    "implementation of the subset this project uses; no ros2cli wheel "
                    "exists)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="Call `ros2 <command> -h` for more detailed usage.")
    commands = parser.add_subparsers(dest="command", metavar="Commands")
    commands.required = True
    for module in COMMANDS:
        module.add_parser(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    real = real_ros2cli_command(argv)
    if real is not None:
        sys.stdout.flush()
        os.execv(real[0], real)
    try:
        sys.stdout.reconfigure(line_buffering=True)
    except (AttributeError, ValueError):
        pass
    args = build_parser().parse_args(argv)
    _install_signal_handlers()
    code = _run(args)
    if teardown_hung():  # the command is done; DDS's destructors would hang the exit again
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


def _run(args) -> int:
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(str(exc), file=sys.stderr, flush=True)
        return exc.code
    except KeyboardInterrupt:
        return 0
    except BrokenPipeError:
        # `ros2 topic echo ... | head`: the reader went away.
        try:
            sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - avoid a second error at exit
        except OSError:
            pass
        return 0


if __name__ == "__main__":
    sys.exit(main())
