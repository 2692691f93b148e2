"""The `swarmspec` command line: one module per command; every print and exit code is here.

Exit codes: 0 success (warnings allowed), 1 the mission has errors (or is
unrealizable, or a run breaks it), 2 the tool could not run (missing or
unreadable file, bad arguments). With `--format json`, every command prints
exactly one JSON document on stdout, whatever the outcome (`cli/output.py`).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from types import ModuleType
from typing import NoReturn

# Every array here is small (a few robots, one grid): a BLAS thread pool only costs start-up
# time and CPU (25 ms of a 0.35 s check). Set before numpy is imported; the user's setting
# wins.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from swarmspec import __version__  # noqa: E402
from swarmspec.cli import lint  # noqa: E402
from swarmspec.cli.common import EXIT_CANNOT_RUN, EXIT_ERRORS, EXIT_OK  # noqa: E402
from swarmspec.cli.output import usage_error  # noqa: E402

__all__ = ["EXIT_CANNOT_RUN", "EXIT_ERRORS", "EXIT_OK", "build_parser", "main"]

COMMANDS = {"lint": "lint", "fmt": "fmt", "demo": "demo", "compile": "compile",
            "simulate": "simulate", "campaign": "campaign", "monitor": "monitor",
            "demo-waypoint": "waypoint", "check": "check", "explain": "explain", "play": "play",
            "graph": "graph", "lsp": "lsp"}
"""Command name -> its module in swarmspec.cli, whose `add_parser(sub)` registers it; the
order is the help's order."""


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


def command(name: str) -> ModuleType:
    """The module of one command (imported on demand: `check` needs no code generator,
    simulator or plotting, and does not pay for importing them)."""
    return importlib.import_module(f"swarmspec.cli.{COMMANDS[name]}")


def build_parser(commands: Sequence[str] = tuple(COMMANDS)) -> argparse.ArgumentParser:
    parser = _Parser(
        prog="swarmspec",
        description="Compile robot-swarm missions (.swarm files) into verified controllers.",
        epilog=lint.EXAMPLES, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"swarmspec {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in commands:
        command(name).add_parser(sub)
    return parser


def _wants_json(argv: Sequence[str]) -> bool:
    return "--format=json" in argv or any(a == "--format" and b == "json"
                                          for a, b in zip(argv, argv[1:], strict=False))


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    # a named command needs only its own module; anything else (help, errors) gets them all
    parser = build_parser(argv[:1] if argv and argv[0] in COMMANDS else tuple(COMMANDS))
    try:
        args = parser.parse_args(argv)
    except UsageError as exc:
        print(exc.usage + str(exc), file=sys.stderr)
        if _wants_json(argv):
            command = next((a for a in argv if not a.startswith("-")), None)
            usage_error(command if command in COMMANDS else None, str(exc))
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
