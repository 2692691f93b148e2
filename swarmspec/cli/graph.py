"""`swarmspec graph FILE`: the transition system or the strategy as DOT or JSON."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from swarmspec import files, pipeline
from swarmspec.cli.common import EXIT_ERRORS, EXIT_OK, add_command, load
from swarmspec.cli.output import Output, envelope

EXAMPLES = """\
examples:
  swarmspec graph specs/paper_case.swarm --what dfts | dot -Tsvg
  swarmspec graph specs/paper_case.swarm --what strategy --format json
  swarmspec graph specs/unrealizable/slow_robots.swarm --what dfts --pruned
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "graph", "print the transition system or the strategy as DOT or JSON",
                    run, EXAMPLES)
    p.add_argument("file", metavar="FILE")
    p.add_argument("--what", choices=("dfts", "strategy"), default="dfts")
    p.add_argument("--format", choices=("dot", "json"), default="dot",
                   help="dot (default) or json: one document (docs/cli-output.schema.json) "
                        "holding the graph, or, with -o, saying where it was written")
    p.add_argument("--pruned", action="store_true",
                   help="with --what dfts: also the moves the QP stage dropped, marked (DOT: "
                        "dashed red) with its reason")
    p.add_argument("-o", "--output", metavar="OUT", help="write to OUT instead of stdout")


def graph(what: str, checked: pipeline.Checked, as_json: bool, pruned: bool = False
          ) -> dict[str, Any] | str | None:
    """The graph as data (`as_json`) or as DOT text; None when there is no strategy to show."""
    from swarmspec.abstraction import feasibility
    from swarmspec.abstraction.dfts import edge_kind
    from swarmspec.viz import graph_export as gx

    mission = checked.mission
    assert mission is not None
    if what == "dfts":
        if not pruned:
            d = feasibility.abstract(mission, checked.dfts).dfts  # the model synthesis uses
            return gx.dfts_data(d) if as_json else gx.dfts_dot(d)
        final, _ = pipeline.synthesize_abstraction(checked)  # with the moves refine drops
        dropped = [(a, b, edge_kind(final.geometric, a, b) or "", f.reason)
                   for (a, b), f in zip(final.pruned.edges, final.pruned.failures,
                                        strict=True)]
        return (gx.dfts_data(final.dfts, dropped) if as_json
                else gx.dfts_dot(final.dfts, dropped))
    result = pipeline.synthesize(checked)
    if not result.realizable or result.strategy is None:
        return None
    return (gx.strategy_data(mission, result.strategy) if as_json
            else gx.strategy_dot(mission, result.strategy))


@envelope("graph")
def run(args: argparse.Namespace, out: Output) -> int:
    from swarmspec.viz.graph_export import to_json

    if args.pruned and args.what != "dfts":
        return out.cannot_run("--pruned goes with --what dfts (a strategy uses no pruned move)")
    checked = load(args.file, out)
    if isinstance(checked, int):
        return checked
    shown = graph(args.what, checked, out.json, args.pruned)
    if shown is None:
        print(f"{checked.source.name}: unrealizable, there is no strategy to show",
              file=sys.stderr)
        return EXIT_ERRORS
    text = shown if isinstance(shown, str) else to_json(shown) + "\n"
    if out.json:
        out.result = {"what": args.what, "output": args.output,
                      "graph": None if args.output else shown}
    if args.output:
        try:
            files.write_text(args.output, text)
        except OSError as exc:
            return out.cannot_run(f"cannot write {args.output}: {exc.strerror}")
    elif out.text:
        sys.stdout.write(text)
    return EXIT_OK
