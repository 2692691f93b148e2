"""The `swarmspec` command line.

Exit codes: 0 success (warnings allowed), 1 the mission has errors (or is
unrealizable), 2 the tool could not run (missing or unreadable file).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence

from swarmspec import __version__
from swarmspec.diagnostics import render_all, render_json, summary
from swarmspec.frontend import FrontEndResult, SourceError, load

EXIT_OK, EXIT_ERRORS, EXIT_CANNOT_RUN = 0, 1, 2

EPILOG = """\
examples:
  swarmspec lint specs/paper_case.swarm
  swarmspec lint --format json specs/*.swarm
"""


def _print_diagnostics(result: FrontEndResult, fmt: str) -> None:
    if not result.diagnostics:
        return
    if fmt == "json":
        print(render_json(result.diagnostics))
    else:
        print(render_all(result.diagnostics, result.source), file=sys.stderr)


def front_end(path: str, fmt: str = "text", quiet_ok: bool = False) -> FrontEndResult | int:
    """Load a mission and print its diagnostics; an exit code if it cannot go on."""
    try:
        result = load(path)
    except SourceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_CANNOT_RUN
    _print_diagnostics(result, fmt)
    if not result.ok:
        if fmt == "text":
            print(f"{path}: {summary(result.diagnostics)}", file=sys.stderr)
        return EXIT_ERRORS
    return result


def cmd_lint(args: argparse.Namespace) -> int:
    worst = EXIT_OK
    for path in args.files:
        outcome = front_end(path, args.format)
        if isinstance(outcome, int):
            worst = max(worst, outcome)
        elif args.format == "text":
            print(f"{path}: ok ({summary(outcome.diagnostics)})")
    return worst


def cmd_demo(args: argparse.Namespace) -> int:
    print(f"== lint {args.file}")
    outcome = front_end(args.file)
    if isinstance(outcome, int):
        return outcome
    mission = outcome.mission
    assert mission is not None
    print(f"{args.file}: mission '{mission.name}' is valid: {mission.grid.columns} x "
          f"{mission.grid.rows} grid, {mission.swarm.robots} robots, "
          f"{len(mission.formations)} formations, {len(mission.assumptions)} assumptions, "
          f"{len(mission.guarantees)} guarantees")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="swarmspec",
        description="Compile robot-swarm missions (.swarm files) into verified controllers.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"swarmspec {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def add(name: str, handler: Callable[[argparse.Namespace], int], help_text: str,
            epilog: str = "") -> argparse.ArgumentParser:
        p = sub.add_parser(name, help=help_text, description=help_text, epilog=epilog,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(handler=handler)
        return p

    lint = add("lint", cmd_lint, "check .swarm files and report every problem", EPILOG)
    lint.add_argument("files", nargs="+", metavar="FILE")
    lint.add_argument("--format", choices=("text", "json"), default="text",
                      help="text (default, with source excerpts) or json (one object per line)")

    demo = add("demo", cmd_demo, "run the whole pipeline on a mission",
               "example:\n  swarmspec demo specs/paper_case.swarm\n")
    demo.add_argument("file", metavar="FILE")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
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
