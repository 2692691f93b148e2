"""`swarmspec lint FILE...|-`: every problem of each mission, rustc-style or as JSON."""

from __future__ import annotations

import argparse

from swarmspec import pipeline
from swarmspec.cli.common import EXIT_OK, add_command, add_format, expand, load
from swarmspec.cli.output import Output, envelope
from swarmspec.diagnostics import summary

EXAMPLES = """\
examples:
  swarmspec lint specs/paper_case.swarm
  swarmspec lint specs/                      # every .swarm file under specs/
  swarmspec lint --format json specs/*.swarm
  cat mission.swarm | swarmspec lint --stdin-filename mission.swarm -
exit status: 0 no errors (warnings allowed), 1 errors, 2 a file cannot be read
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "lint", "check .swarm files and report every problem", run, EXAMPLES)
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="a .swarm file, a directory of them, or - for standard input")
    add_format(p, "text (default, with source excerpts)")
    p.add_argument("-v", "--verbose", action="store_true",
                   help="also say which GR(1) class (init, safety, liveness) each assume "
                        "and guarantee is")


@envelope("lint")
def run(args: argparse.Namespace, out: Output) -> int:
    worst = EXIT_OK
    for path in expand(args.files):
        outcome = load(path, out, args.stdin_filename, assumptions=True)
        if isinstance(outcome, int):
            worst = max(worst, outcome)
        elif out.text:
            print(f"{outcome.source.name}: ok ({summary(outcome.diagnostics)})")
            if args.verbose:
                print_classes(outcome)
    return worst


def print_classes(checked: pipeline.Checked) -> None:
    """Which GR(1) class each assumption and guarantee was put in."""
    mission = checked.mission
    assert mission is not None
    for role, clauses in (("assume", mission.assumptions), ("guarantee", mission.guarantees)):
        for clause in clauses:
            text = " ".join(clause.text.split())
            print(f"  line {clause.span.line}: {role} ({clause.kind.value}): {text}")
