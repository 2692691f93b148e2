"""`swarmspec play FILE`: play the mission's game in the terminal.

For an unrealizable mission the user moves the swarm and swarmspec answers with the
environment's winning inputs (the counter-strategy of `swarmspec explain`); for a
realizable one the user picks the inputs and swarmspec answers with the strategy's move.
Each turn shows the map and a numbered list; a number picks, Enter takes the first entry,
`q` (or the end of the input) stops. Plain lines on standard input drive it from a script.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from typing import TextIO

from swarmspec import pipeline
from swarmspec.cli.common import EXIT_OK, add_command, in_range, load
from swarmspec.cli.explain import inputs_text, position_text
from swarmspec.cli.output import Output, envelope
from swarmspec.controller.params import Param
from swarmspec.limits import MAX_LISTED, MAX_MAP_COLUMNS
from swarmspec.mission import Mission

EXAMPLES = """\
examples:
  swarmspec play specs/unrealizable/battery_drain.swarm   # you move, the environment wins
  swarmspec play specs/paper_case.swarm                    # you set inputs, the strategy moves
  printf '2\\n2\\nq\\n' | swarmspec play specs/paper_case.swarm
"""

STEPS = Param(None, "turns", kind="integer", minimum=1, maximum=100_000)
"""`--steps`, checked like the other commands' arguments (argparse, exit code 2)."""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "play", "play the game: you move the swarm against the environment's "
                                 "winning strategy (unrealizable), or set the inputs against "
                                 "the strategy (realizable)", run, EXAMPLES)
    p.add_argument("file", metavar="FILE", help="a .swarm file")
    p.add_argument("--steps", type=in_range(STEPS), default=200, metavar="N",
                   help="stop after N turns (default 200)")


def draw(mission: Mission, cell: tuple[int, int], out: TextIO) -> None:
    grid = mission.grid
    if grid.columns > MAX_MAP_COLUMNS:
        return
    for r in reversed(range(grid.rows)):
        row = ["@" if (c, r) == cell else "#" if (c, r) in grid.obstacles else "."
               for c in range(grid.columns)]
        print("    " + " ".join(row), file=out)


def choose(lines: Iterator[str], count: int, out: TextIO) -> int | None:
    """The index the user picks among `count` entries (None: quit)."""
    while True:
        print("  > ", end="", file=out)
        out.flush()
        line = next(lines, None)
        if line is None or line.strip().lower() in ("q", "quit", "exit"):
            return None
        text = line.strip()
        if not text:
            return 0
        if text.isdigit() and 1 <= int(text) <= count:
            return int(text) - 1
        print(f"  pick a number from 1 to {count}, Enter for 1, or q to stop", file=out)


@envelope("play")
def run(args: argparse.Namespace, out: Output) -> int:
    checked = load(args.file, out)
    if isinstance(checked, int):
        return checked
    mission = checked.mission
    assert mission is not None
    explained = pipeline.explain(checked)
    lines = iter(sys.stdin.readline, "")
    if explained.result.realizable:
        assert explained.result.strategy is not None
        _play_inputs(mission, explained.result.strategy, lines, int(args.steps), sys.stdout)
    elif explained.diagnosis is not None and explained.diagnosis.counter is not None:
        _play_moves(mission, explained.diagnosis, lines, int(args.steps), sys.stdout)
    else:
        why = explained.diagnosis.reason.line if explained.diagnosis else "unrealizable"
        print(f"{checked.source.name}: {why}: there is no game to play")
    return EXIT_OK


def _play_moves(mission: Mission, diagnosis: object, lines: Iterator[str], steps: int,
                out: TextIO) -> None:
    """The user moves the swarm; the counter-strategy picks the inputs."""
    from swarmspec.synthesis.counter import Position
    from swarmspec.synthesis.reasons import Diagnosis

    assert isinstance(diagnosis, Diagnosis) and diagnosis.counter and diagnosis.play
    counter, names = diagnosis.counter, mission.formation_names
    print(f"unrealizable: {diagnosis.reason.line}", file=out)
    print("you move the swarm; the environment plays its winning strategy", file=out)
    pos, memory = diagnosis.play.positions[0], 0
    seen: dict[tuple[Position, int], int] = {}
    for turn in range(steps):
        if (pos, memory) in seen:
            print(f"  (step {seen[pos, memory]} again: the environment can answer the same "
                  "way forever)", file=out)
        seen.setdefault((pos, memory), turn)
        print(f"step {turn}: {position_text(mission, pos)}", file=out)
        draw(mission, (pos.state[1], pos.state[2]), out)
        inputs, memory = counter.respond(pos, memory)
        moves = counter.moves(pos, inputs)
        said = inputs_text(mission, inputs)
        if said:
            print(f"  the environment sets {said}", file=out)
        if not moves:
            print("  the swarm has no move the safety guarantees allow: the environment wins",
                  file=out)
            return
        for k, (f, c, r) in enumerate(moves, start=1):
            print(f"  {k}. ({c},{r}) {names[f]}", file=out)
        pick = choose(lines, len(moves), out)
        if pick is None:
            break
        pos = Position(moves[pick], inputs)
    print("stopped: whatever the swarm does, the environment's strategy keeps it from the "
          "core's guarantees", file=out)


def _play_inputs(mission: Mission, strategy: object, lines: Iterator[str], steps: int,
                 out: TextIO) -> None:
    """The user picks the inputs; the strategy moves the swarm."""
    from swarmspec.synthesis.strategy import Strategy

    assert isinstance(strategy, Strategy)
    print("realizable: you set the inputs (within the assumptions); the strategy moves the "
          "swarm", file=out)
    cell = strategy.starts[0][0] if strategy.starts else mission.start.cells[0]
    options = strategy.initial_valuations(cell)
    node: int | None = None
    entered = None
    for turn in range(steps):
        if not options:
            print("  no inputs keep the assumptions here: every run breaks one", file=out)
            return
        shown = options[:MAX_LISTED]
        print("  the environment's options:" if turn else "  initial inputs:", file=out)
        for k, v in enumerate(shown, start=1):
            print(f"  {k}. {inputs_text(mission, v) or 'no inputs'}", file=out)
        pick = choose(lines, len(shown), out)
        if pick is None:
            break
        valuation = shown[pick]
        node = (strategy.initial_node(cell, valuation) if node is None or entered is None
                else strategy.next_node(node, entered, valuation))
        if node is None:  # initial_valuations lists only admissible ones
            print("  these inputs break an initial assumption", file=out)
            return
        entered = valuation
        (c, r), f = strategy.outputs[node]
        print(f"step {turn}: the swarm goes to ({c},{r}) {f} (pursuing guarantee "
              f"{strategy.goals[node] + 1})", file=out)
        draw(mission, (c, r), out)
        options = strategy.admissible(node, entered)
    print("stopped", file=out)
