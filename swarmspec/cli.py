"""The `swarmspec` command line.

Exit codes: 0 success (warnings allowed), 1 the mission has errors (or is
unrealizable), 2 the tool could not run (missing or unreadable file).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from typing import Any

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


def _check_report(path: str, res: Any) -> dict[str, Any]:
    why = res.explanation
    return {
        "file": path, "realizable": res.realizable, "backend": res.backend,
        "dfts": {"states": res.states, "edges": res.edges},
        "strategy_nodes": res.strategy_nodes, "timings": res.timings,
        "explanation": None if why is None else {
            "kind": why.kind, "message": why.message,
            "core": [{"file": c.span.file, "line": c.span.line, "column": c.span.column,
                      "text": c.text} for c in why.core]},
    }


def cmd_check(args: argparse.Namespace) -> int:
    """Synthesize; exit 0 realizable, 1 unrealizable or errors, 2 cannot run."""
    import json
    import time

    from swarmspec import synth
    t0 = time.perf_counter()
    outcome = front_end(args.file, args.format)
    if isinstance(outcome, int):
        return outcome
    assert outcome.mission is not None
    front = time.perf_counter() - t0
    try:
        res = synth.synthesize(outcome.mission, backend=args.backend)
    except ImportError as exc:
        print(f"error: the {args.backend} back end cannot run: {exc}", file=sys.stderr)
        return EXIT_CANNOT_RUN
    except synth.InternalError as exc:
        print(f"internal error: {exc}", file=sys.stderr)
        return EXIT_CANNOT_RUN
    res.timings["front end"] = round(front, 4)
    if args.format == "json":
        print(json.dumps(_check_report(args.file, res), sort_keys=True))
        return EXIT_OK if res.realizable else EXIT_ERRORS
    verdict = "realizable" if res.realizable else "unrealizable"
    print(f"{args.file}: {verdict} ({res.backend} back end)")
    print(f"  transition system: {res.states} states, {res.edges} edges")
    if res.realizable:
        print(f"  strategy: {res.strategy_nodes} nodes")
    else:
        why = res.explanation
        assert why is not None
        print(f"  why: {why.message}")
        if why.core:
            print("  a minimal set of guarantees that is already unrealizable:")
            for c in why.core:
                print(f"    {c.span.file}:{c.span.line}:{c.span.column}: guarantee {c.text}")
    stages = ", ".join(f"{k} {v:.3f} s" for k, v in res.timings.items())
    print(f"  time: {stages}; total {time.perf_counter() - t0:.3f} s")
    return EXIT_OK if res.realizable else EXIT_ERRORS


def cmd_graph(args: argparse.Namespace) -> int:
    from swarmspec import dfts as dfts_mod
    from swarmspec import graph_export as gx
    from swarmspec import synth
    outcome = front_end(args.file)
    if isinstance(outcome, int):
        return outcome
    mission = outcome.mission
    assert mission is not None
    if args.what == "dfts":
        d = dfts_mod.build(mission)
        text = gx.to_json(gx.dfts_data(d)) + "\n" if args.format == "json" else gx.dfts_dot(d)
    else:
        res = synth.synthesize(mission, backend="explicit")
        if not res.realizable or res.strategy is None:
            print(f"{args.file}: unrealizable, there is no strategy to show", file=sys.stderr)
            return EXIT_ERRORS
        text = (gx.to_json(gx.strategy_data(mission, res.strategy)) + "\n"
                if args.format == "json" else gx.strategy_dot(mission, res.strategy))
    if args.output:
        with open(args.output, "w", encoding="utf-8") as fh:
            fh.write(text)
    else:
        sys.stdout.write(text)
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

    check = add("check", cmd_check, "synthesize a strategy: is the mission realizable?",
                "examples:\n  swarmspec check specs/paper_case.swarm\n"
                "  swarmspec check --backend tulip specs/paper_case.swarm\n"
                "exit status: 0 realizable, 1 unrealizable or errors, 2 cannot run\n")
    check.add_argument("file", metavar="FILE")
    check.add_argument("--backend", choices=("omega", "explicit", "tulip"), default="omega",
                       help="omega (default: BDD game, cross-checked), explicit (numpy only), "
                            "or tulip (the reference tool, slow)")
    check.add_argument("--format", choices=("text", "json"), default="text")

    graph = add("graph", cmd_graph, "print the transition system or the strategy as DOT or JSON",
                "examples:\n  swarmspec graph specs/paper_case.swarm --what dfts | dot -Tsvg\n"
                "  swarmspec graph specs/paper_case.swarm --what strategy --format json\n")
    graph.add_argument("file", metavar="FILE")
    graph.add_argument("--what", choices=("dfts", "strategy"), default="dfts")
    graph.add_argument("--format", choices=("dot", "json"), default="dot")
    graph.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout")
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
