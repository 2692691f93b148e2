"""`swarmspec check FILE`: is the mission realizable? Sizes and per-stage times."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any

from swarmspec import pipeline
from swarmspec.cli.common import (
    EXIT_CANNOT_RUN,
    EXIT_ERRORS,
    EXIT_OK,
    add_command,
    load,
    print_why,
    warn_if_vacuous,
)
from swarmspec.cli.lint import add_stdin_filename
from swarmspec.cli.output import Output, envelope
from swarmspec.synthesis import BACKENDS, InternalError, SynthesisResult

EXAMPLES = """\
examples:
  swarmspec check specs/paper_case.swarm
  swarmspec check --backend tulip specs/paper_case.swarm
  swarmspec check --format json - < mission.swarm
exit status: 0 realizable, 1 unrealizable or errors, 2 cannot run
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "check", "synthesize a strategy: is the mission realizable?", run,
                    EXAMPLES)
    p.add_argument("file", metavar="FILE", help="a .swarm file, or - for standard input")
    p.add_argument("--backend", choices=tuple(BACKENDS), default="omega",
                   help="; ".join(f"{name}: {b.description}" for name, b in BACKENDS.items()))
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help="text (default) or json (one document, docs/cli-output.schema.json)")
    add_stdin_filename(p)


@envelope("check")
def run(args: argparse.Namespace, out: Output) -> int:
    """Synthesize; exit 0 realizable, 1 unrealizable or errors, 2 cannot run."""
    t0 = time.perf_counter()
    checked = load(args.file, out, args.stdin_filename)
    if isinstance(checked, int):
        return checked
    path = checked.source.name
    front = time.perf_counter() - t0
    try:
        result = pipeline.synthesize(checked, backend=args.backend)
    except ImportError as exc:
        return out.cannot_run(f"the {args.backend} back end cannot run: {exc}")
    except InternalError as exc:
        print(f"internal error: {exc}", file=sys.stderr)
        out.error = f"internal error: {exc}"
        return EXIT_CANNOT_RUN
    result.timings["front end"] = round(front, 4)
    if out.json:
        out.result = report(path, result)
    else:
        print_report(path, result, time.perf_counter() - t0)
    return EXIT_OK if result.realizable else EXIT_ERRORS


def print_report(path: str, result: SynthesisResult, total: float | None = None) -> None:
    verdict = "realizable" if result.realizable else "unrealizable"
    print(f"{path}: {verdict} ({result.backend} back end)")
    print(f"  transition system: {result.states} states, {result.edges} edges")
    dropped = result.details.get("pruned_moves", 0)
    if dropped:
        print(f"    ({dropped} geometrically possible moves dropped: in simulation the QP "
              "does not carry them out within settle_time)")
    if result.realizable:
        print(f"  strategy: {result.strategy_nodes} nodes")
        warn_if_vacuous(path, result)
    else:
        print_why(result, sys.stdout)
    stages = ", ".join(f"{k} {v:.3f} s" for k, v in result.timings.items())
    print(f"  time: {stages}" + (f"; total {total:.3f} s" if total is not None else ""))


def report(path: str, result: SynthesisResult) -> dict[str, Any]:
    """The JSON report of `check --format json`."""
    why = result.explanation
    return {
        "file": path, "realizable": result.realizable, "backend": result.backend,
        "dfts": {"states": result.states, "edges": result.edges},
        "strategy_nodes": result.strategy_nodes, "timings": result.timings,
        "explanation": None if why is None else {
            "kind": why.kind, "message": why.message,
            "core": [{"file": c.span.file, "line": c.span.line, "column": c.span.column,
                      "text": c.text} for c in why.core]},
    }
