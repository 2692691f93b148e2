"""The `swarmspec` command line: one module per command; every print and exit code is here.

Exit codes: 0 success (warnings allowed), 1 the mission has errors (or is
unrealizable, or a run breaks it), 2 the tool could not run (missing or
unreadable file, bad arguments). With `--format json`, every command prints
exactly one JSON document on stdout, whatever the outcome (`cli/output.py`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import NoReturn

from swarmspec import __version__
from swarmspec.cli import (
    campaign,
    check,
    compile,
    demo,
    fmt,
    graph,
    lint,
    lsp,
    monitor,
    simulate,
    waypoint,
)
from swarmspec.cli.common import EXIT_CANNOT_RUN, EXIT_ERRORS, EXIT_OK
from swarmspec.cli.output import usage_error

__all__ = ["EXIT_CANNOT_RUN", "EXIT_ERRORS", "EXIT_OK", "build_parser", "main"]

COMMANDS = (lint, fmt, demo, compile, simulate, campaign, monitor, waypoint, check, graph, lsp)
"""Each command module's `add_parser(sub)` registers it; the order is the help's order."""

COMMAND_NAMES: set[str] = set()
"""The sub-commands' names, as `build_parser` registered them."""


class UsageError(Exception):
    """Bad arguments: argparse's message, and the usage of the (sub-)command."""

    def __init__(self, message: str, usage: str) -> None:
        super().__init__(message)
        self.usage = usage


class _Parser(argparse.ArgumentParser):
    """An argument parser that raises on bad arguments (so `main` can answer in JSON)
    instead of exiting; argparse's sub-command parsers are made of the same class."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: error: {message}", self.format_usage())


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="swarmspec",
        description="Compile robot-swarm missions (.swarm files) into verified controllers.",
        epilog=lint.EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"swarmspec {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    COMMAND_NAMES.update(sub.choices)
    return parser


def _wants_json(argv: Sequence[str]) -> bool:
    return "--format=json" in argv or any(a == "--format" and b == "json"
                                          for a, b in zip(argv, argv[1:], strict=False))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(exc.usage + str(exc), file=sys.stderr)
        if _wants_json(argv):
            command = next((a for a in argv if not a.startswith("-")), None)
            usage_error(command if command in COMMAND_NAMES else None, str(exc))
        return EXIT_CANNOT_RUN
    if not getattr(args, "handler", None):
        parser.print_help()
        return EXIT_CANNOT_RUN
    try:
        return int(args.handler(args))
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
