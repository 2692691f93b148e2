"""`swarmspec explain FILE`: why a mission is unrealizable, in cells, formations and inputs.

The reason class first, in one line; then the core (guarantees, and the assumptions that
matter), the environment's counter-play (a numbered prefix and a loop), and for pruned-move
causes the dropped moves on the way with the QP stage's reason per kind. `--state` /
`--move` instead say why one abstract state or move is absent, or that it is present.
"""

from __future__ import annotations

import argparse
import re
import sys
from typing import TYPE_CHECKING, Any

from swarmspec import pipeline
from swarmspec.cli.check import reason_json
from swarmspec.cli.common import EXIT_ERRORS, EXIT_OK, add_command, add_format, load
from swarmspec.cli.output import Output, envelope
from swarmspec.frontend.resolve.context import did_you_mean
from swarmspec.mission import Clause, Mission

if TYPE_CHECKING:
    from swarmspec.controller.program import State, Valuation
    from swarmspec.synthesis.counter import Play, Position
    from swarmspec.synthesis.reasons import Diagnosis

EXAMPLES = """\
examples:
  swarmspec explain specs/unrealizable/battery_drain.swarm
  swarmspec explain specs/unrealizable/walled_goal.swarm --plot /tmp/counter.png
  swarmspec explain specs/paper_case.swarm --state "(3,3) triangle"
  swarmspec explain specs/paper_case.swarm --move "(2,4) horizon -> (3,4) horizon"
exit status: 0 realizable (or --state/--move answered), 1 unrealizable or errors,
2 cannot run
"""

STATE = re.compile(r"^\s*\(\s*(-?\d+)\s*,\s*(-?\d+)\s*\)\s*([A-Za-z_][A-Za-z0-9_]*)\s*$")


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "explain", "why a mission is unrealizable: reason, core, counter-play",
                    run, EXAMPLES)
    p.add_argument("file", metavar="FILE", help="a .swarm file, or - for standard input")
    query = p.add_mutually_exclusive_group()
    query.add_argument("--state", metavar='"(c,r) F"',
                       help="why this abstract state is absent from the abstraction")
    query.add_argument("--move", metavar='"(c,r) F -> (c,r) G"',
                       help="why this move is absent from the abstraction")
    p.add_argument("--plot", metavar="OUT.png", help="draw the counter-play on the map")
    add_format(p)


def parse_state(text: str) -> State | None:
    m = STATE.match(text)
    return None if m is None else ((int(m[1]), int(m[2])), m[3])


def parse_query(args: argparse.Namespace) -> tuple[State, State | None] | str:
    """The state or move asked about, or why the argument is malformed."""
    if args.state is not None:
        state = parse_state(args.state)
        return (state, None) if state else \
            f"--state {args.state!r}: write a state as \"(c,r) FORMATION\", e.g. \"(0,0) line\""
    parts = args.move.split("->")
    source, target = (parse_state(p) for p in parts) if len(parts) == 2 else (None, None)
    if source is None or target is None:
        return (f"--move {args.move!r}: write a move as \"(c,r) F -> (c,r) G\", e.g. "
                "\"(0,0) line -> (1,0) line\"")
    return source, target


@envelope("explain")
def run(args: argparse.Namespace, out: Output) -> int:
    query = parse_query(args) if args.state is not None or args.move is not None else None
    if isinstance(query, str):
        return out.cannot_run(query)
    checked = load(args.file, out, args.stdin_filename)
    if isinstance(checked, int):
        return checked
    mission = checked.mission
    assert mission is not None
    path = checked.source.name
    if query is not None:
        problem = unknown_formation(mission, path, query, "--state" if args.state else "--move")
        if problem is not None:
            return out.cannot_run(problem)
        return answer(mission, checked, query, out)
    explained = pipeline.explain(checked)
    if out.json:
        out.result = report(path, mission, explained)
    else:
        print_report(path, mission, explained)
    if args.plot and explained.diagnosis is not None and explained.diagnosis.play is not None:
        from swarmspec.viz.counter_play import plot_counter_play

        try:
            plot_counter_play(mission, explained.diagnosis.play, args.plot)
        except OSError as exc:
            return out.cannot_run(f"cannot write {args.plot}: {exc.strerror}")
        if out.text:
            print(f"  counter-play drawn: {args.plot}")
    return EXIT_OK if explained.result.realizable else EXIT_ERRORS


def unknown_formation(mission: Mission, path: str, query: tuple[State, State | None],
                      option: str) -> str | None:
    """Why the state or move asked about names no formation of the mission, or None: a
    typo, not an answer ("absent"), so it is refused like any bad argument."""
    names = mission.formation_names
    for state in (s for s in query if s is not None):
        name = state[1]
        if name not in names:
            hint = did_you_mean(name, names)
            first = mission.formations[0].span
            return (f"{option} {state_text(state)!r}: {path} has no formation '{name}'"
                    f"{f'; {hint}' if hint else ''} (it declares {', '.join(names)}, from "
                    f"{first.file}:{first.line}:{first.column} on)")
    return None


def answer(mission: Mission, checked: pipeline.Checked, query: tuple[State, State | None],
           out: Output) -> int:
    """--state / --move: present, or why not."""
    from swarmspec.abstraction import pruning

    src, dst = query
    abstraction, _ = pipeline.synthesize_abstraction(checked)  # with the moves refine drops
    found = pruning.presence(mission, abstraction, src, dst)
    what = state_text(src) + ("" if dst is None else f" -> {state_text(dst)}")
    if out.json:
        out.result = {"file": checked.source.name, "query": {
            "kind": "state" if dst is None else "move", "text": what, **found.to_json()}}
    else:
        head = "present" if found.status == "present" else f"absent ({found.status})"
        print(f"{what}: {head}: {found.message}")
        if found.fix:
            print(f"  fix: {found.fix}")
    return EXIT_OK


def state_text(state: State) -> str:
    (c, r), f = state
    return f"({c},{r}) {f}"


def clause_json(clause: Clause) -> dict[str, Any]:
    s = clause.span
    return {"file": s.file, "line": s.line, "column": s.column, "text": clause.text}


def inputs_text(mission: Mission, valuation: Valuation) -> str:
    parts = [f"{inp.name} = {str(inp.domain[v]).lower()}"
             for inp, v in zip(mission.inputs, valuation, strict=True)]
    return ", ".join(parts)


def position_json(mission: Mission, k: int, pos: Position) -> dict[str, Any]:
    f, c, r = pos.state
    return {"step": k, "cell": [c, r], "formation": mission.formation_names[f],
            "inputs": {inp.name: inp.domain[v]
                       for inp, v in zip(mission.inputs, pos.inputs, strict=True)}}


def position_text(mission: Mission, pos: Position) -> str:
    f, c, r = pos.state
    text = f"({c},{r}) {mission.formation_names[f]}"
    inputs = inputs_text(mission, pos.inputs)
    return f"{text:<24} {inputs}" if inputs else text


def denied_clause(diagnosis: Diagnosis, play: Play) -> Clause | None:
    """The liveness guarantee the loop never meets."""
    if play.denied is None or diagnosis.game is None:
        return None
    mission = diagnosis.game.mission
    chosen = [mission.guarantees[i] for i in diagnosis.game.clauses.chosen]
    liveness = [c for c in chosen if c.kind.value == "liveness"]
    return liveness[play.denied] if play.denied < len(liveness) else None


def play_lines(mission: Mission, diagnosis: Diagnosis, play: Play) -> list[str]:
    lines = []
    for k, pos in enumerate(play.positions):
        mark = "loop> " if play.loop == k else "      "
        lines.append(f"  {mark}{k:>3}  {position_text(mission, pos)}")
    if play.loop is not None:
        denied = denied_clause(diagnosis, play)
        lines.append(f"        then back to step {play.loop}, forever"
                     + (f": 'guarantee {denied.text}' is never met" if denied else ""))
    elif play.blocked is not None:
        sets = inputs_text(mission, play.blocked)
        lines.append(f"        then {f'the environment sets {sets} and ' if sets else ''}the "
                     "swarm has no move the safety guarantees allow")
    return lines


def print_report(path: str, mission: Mission, explained: pipeline.Explained) -> None:
    result = explained.result
    if result.realizable:
        print(f"{path}: realizable: there is nothing to explain (swarmspec check {path} for "
              "the strategy, swarmspec play to try it)")
        return
    print(f"{path}: unrealizable")
    d = explained.diagnosis
    if d is None:
        why = result.explanation
        print(f"  why: {why.message if why else 'unknown'}")
        return
    print(f"  reason: {d.reason.line}")
    print_core(d, sys.stdout)
    if d.play is not None:
        print("  counter-play (the environment's winning strategy; the swarm heads for the "
              "goal it is denied):")
        for line in play_lines(mission, d, d.play):
            print(line)
    if explained.pruned:
        print("  dropped moves on the way to the goal, by kind:")
        for kind in explained.pruned:
            print(f"    {kind.kind}: {kind.message}")
            print(f"      fix: {kind.fix}")


def print_core(d: Diagnosis, stream: Any) -> None:
    if not d.guarantees:
        print("  core: none (the start is lost before any guarantee applies)", file=stream)
    else:
        print("  core: a minimal set of guarantees that is already unrealizable:", file=stream)
    for c in d.guarantees:
        print(f"    {c.span.file}:{c.span.line}:{c.span.column}: guarantee {c.text}",
              file=stream)
    head = {"conflict": "assumptions that, together, leave no run meeting the core",
            "respected": "assumptions the environment keeps in the counter-play"
            }.get(d.assumptions_role, "")
    if not d.assumptions:
        print("  assumptions that matter: none", file=stream)
        return
    print(f"  {head}:", file=stream)
    for c in d.assumptions:
        print(f"    {c.span.file}:{c.span.line}:{c.span.column}: assume {c.text}", file=stream)


def report(path: str, mission: Mission, explained: pipeline.Explained) -> dict[str, Any]:
    """The JSON report of `explain --format json`."""
    d = explained.diagnosis
    doc: dict[str, Any] = {"file": path, "realizable": explained.result.realizable,
                           "reason": None, "core": None, "counter_play": None, "pruned": []}
    if d is None:
        return doc
    doc["reason"] = reason_json(d.reason)
    doc["core"] = {"guarantees": [clause_json(c) for c in d.guarantees],
                   "assumptions": [clause_json(c) for c in d.assumptions],
                   "assumptions_role": d.assumptions_role}
    play = d.play
    if play is not None:
        steps = [position_json(mission, k, p) for k, p in enumerate(play.positions)]
        denied = denied_clause(d, play)
        doc["counter_play"] = {
            "steps": steps, "loop": play.loop,
            "blocked": None if play.blocked is None else {
                inp.name: inp.domain[v] for inp, v in zip(mission.inputs, play.blocked,
                                                          strict=True)},
            "denied": None if denied is None else clause_json(denied)}
    doc["pruned"] = [k.to_json() for k in explained.pruned]
    return doc
