"""`swarmspec play FILE`: play the mission's game in the terminal.

For an unrealizable mission the user moves the swarm and swarmspec answers with the
environment's winning inputs (the counter-strategy of `swarmspec explain`); for a
realizable one the user picks the inputs and swarmspec answers with the strategy's move.
Each turn shows the map (the swarm `@`, obstacles `#`, each region by its legend letter)
and a numbered list of moves (direction and formation) or inputs; a number picks, Enter
takes the first entry, `q` (or the end of the input) stops. Plain lines on standard input
drive it from a script.
"""

from __future__ import annotations

import argparse
import re
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, TextIO

from swarmspec import pipeline
from swarmspec.cli.common import EXIT_OK, STDIN, add_command, in_range, load
from swarmspec.cli.explain import inputs_text, position_text
from swarmspec.cli.output import Output, envelope
from swarmspec.controller.params import Param
from swarmspec.controller.program import State
from swarmspec.limits import MAX_LISTED, MAX_MAP_COLUMNS
from swarmspec.mission import OBSTACLE, ClauseKind, Mission
from swarmspec.source import SourceFile

if TYPE_CHECKING:  # synthesis is imported where a game is played
    from swarmspec.synthesis.counter import Doom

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


_LEGEND_ENTRY = r"^\s*(\S)\s*=\s*{name}\b"
"""A legend line `G = goal` of the mission file: the glyph the user drew the region with."""


def region_letters(mission: Mission, source: SourceFile) -> dict[str, str]:
    """Region name -> the one letter the map shows it with: its glyph in the file's legend,
    else the first letter of its name not taken yet (upper case, then lower case), else `?`."""
    taken = {"@", "#", "."}
    letters: dict[str, str] = {}
    for region in mission.regions:
        if region.name == OBSTACLE or not region.cells:
            continue
        found = re.match(_LEGEND_ENTRY.format(name=re.escape(region.name)),
                         source.line(region.span.line) or "")
        choices = ([found[1]] if found else []) + [ch for word in (region.name.upper(),
                                                                   region.name.lower())
                                                   for ch in word if ch.isalpha()]
        letter = next((ch for ch in choices if ch not in taken), "?")
        taken.add(letter)
        letters[region.name] = letter
    return letters


def map_key(letters: dict[str, str]) -> str:
    """What the map's letters mean, in one line."""
    regions = ", ".join(f"{letter} {name}" for name, letter in letters.items())
    return f"    (@ the swarm, # obstacle, . free{', ' + regions if regions else ''})"


def draw(mission: Mission, letters: dict[str, str], cell: tuple[int, int], out: TextIO
         ) -> None:
    """The map, top row first: the swarm's cell, obstacles, and each region's letter (the
    first region declared, where regions overlap)."""
    grid = mission.grid
    if grid.columns > MAX_MAP_COLUMNS:
        return
    order = [r for r in mission.regions if r.name in letters]

    def glyph(c: int, r: int) -> str:
        if (c, r) == cell:
            return "@"
        if (c, r) in grid.obstacles:
            return "#"
        return next((letters[g.name] for g in order if (c, r) in g.cells), ".")

    for r in reversed(range(grid.rows)):
        print("    " + " ".join(glyph(c, r) for c in range(grid.columns)), file=out)


def move_text(src: State, dst: State) -> str:
    """A move as the user reads it: where to, in which direction, in which formation."""
    ((c0, r0), f0), ((c1, r1), f1) = src, dst
    step = {(1, 0): "east", (-1, 0): "west", (0, 1): "north", (0, -1): "south"}
    if (c0, r0) != (c1, r1):
        way = f"{step.get((c1 - c0, r1 - r0), 'jump')} to ({c1},{r1})"
        return f"{way} in {f1}" + ("" if f0 == f1 else f" (from {f0})")
    return f"stay at ({c1},{r1}) in {f1}" if f0 == f1 else \
        f"switch to {f1} at ({c1},{r1}) (from {f0})"


def pursued(mission: Mission, goal: int) -> str:
    """The liveness guarantee a strategy node pursues, quoted with its line."""
    liveness = [c for c in mission.guarantees if c.kind is ClauseKind.LIVENESS]
    if not liveness:
        return "no liveness guarantee: keeping the safety ones"
    clause = liveness[goal]
    s = clause.span
    return f"pursuing {s.file}:{s.line}:{s.column}: 'guarantee {' '.join(clause.text.split())}'"


def doom_text(mission: Mission, doom: Doom | None) -> str:
    """What a move loses, after it in the list ('' if the swarm can keep its safety
    guarantees from there whatever the environment does)."""
    if doom is None:
        return ""
    quoted = " and ".join(f"'guarantee {' '.join(mission.guarantees[i].text.split())}'"
                          for i in doom.guarantees) or "the moves the abstraction keeps"
    turns = "1 turn" if doom.turns == 1 else f"{doom.turns} turns"
    return (f"  -- loses {quoted}: from there the environment can leave the swarm no move it "
            f"allows within {turns}")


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
    if args.file == STDIN:
        return out.cannot_run("play reads your moves from standard input, so it cannot read "
                              "the mission there too: give the mission as a file")
    checked = load(args.file, out)
    if isinstance(checked, int):
        return checked
    mission = checked.mission
    assert mission is not None
    explained = pipeline.explain(checked)
    lines = iter(sys.stdin.readline, "")
    board = Board(mission, region_letters(mission, checked.source), sys.stdout)
    if explained.result.realizable:
        assert explained.result.strategy is not None
        _play_inputs(board, explained.result.strategy, lines, int(args.steps))
    elif explained.diagnosis is not None and explained.diagnosis.counter is not None:
        _play_moves(board, explained.diagnosis, lines, int(args.steps))
    else:
        why = explained.diagnosis.reason.line if explained.diagnosis else "unrealizable"
        print(f"{checked.source.name}: {why}: there is no game to play")
    return EXIT_OK


@dataclass(frozen=True)
class Board:
    """Where a game is shown: the mission, its map's letters and the output stream."""

    mission: Mission
    letters: dict[str, str]
    out: TextIO

    def draw(self, cell: tuple[int, int]) -> None:
        draw(self.mission, self.letters, cell, self.out)

    def key(self) -> None:
        """What the map's letters mean, when the map is drawn."""
        if self.mission.grid.columns <= MAX_MAP_COLUMNS:
            print(map_key(self.letters), file=self.out)


def _play_moves(board: Board, diagnosis: object, lines: Iterator[str], steps: int) -> None:
    """The user moves the swarm; the counter-strategy picks the inputs."""
    from swarmspec.synthesis.counter import Position, SafetyRegion
    from swarmspec.synthesis.reasons import Diagnosis

    assert isinstance(diagnosis, Diagnosis) and diagnosis.counter and diagnosis.play
    mission, out = board.mission, board.out
    counter, names = diagnosis.counter, mission.formation_names
    region = SafetyRegion(counter.game)
    print(f"unrealizable: {diagnosis.reason.line}", file=out)
    print("you move the swarm; the environment plays its winning strategy", file=out)
    board.key()
    pos, memory = diagnosis.play.positions[0], 0
    seen: dict[tuple[Position, int], int] = {}
    for turn in range(steps):
        if (pos, memory) in seen:
            print(f"  (step {seen[pos, memory]} again: the environment can answer the same "
                  "way forever)", file=out)
        seen.setdefault((pos, memory), turn)
        print(f"step {turn}: {position_text(mission, pos)}", file=out)
        board.draw((pos.state[1], pos.state[2]))
        inputs, memory = counter.respond(pos, memory)
        moves = counter.moves(pos, inputs)
        said = inputs_text(mission, inputs)
        if said:
            print(f"  the environment sets {said}", file=out)
        if not moves:
            print("  the swarm has no move the safety guarantees allow: the environment wins",
                  file=out)
            return
        here = ((pos.state[1], pos.state[2]), names[pos.state[0]])
        # a move the safety guarantees allow now may still lose them later: those come last,
        # each with the guarantee it loses, so Enter never walks into a dead end
        dooms = [region.doom(Position(m, inputs)) for m in moves]
        order = sorted(range(len(moves)), key=lambda k: dooms[k] is not None)
        for k, m in enumerate(order, start=1):
            f, c, r = moves[m]
            print(f"  {k}. {move_text(here, ((c, r), names[f]))}{doom_text(mission, dooms[m])}",
                  file=out)
        pick = choose(lines, len(moves), out)
        if pick is None:
            break
        pos = Position(moves[order[pick]], inputs)
    print("stopped: whatever the swarm does, the environment's strategy keeps it from the "
          "core's guarantees", file=out)


def _play_inputs(board: Board, strategy: object, lines: Iterator[str], steps: int) -> None:
    """The user picks the inputs; the strategy moves the swarm."""
    from swarmspec.synthesis.strategy import Strategy

    assert isinstance(strategy, Strategy)
    mission, out = board.mission, board.out
    print("realizable: you set the inputs (within the assumptions); the strategy moves the "
          "swarm", file=out)
    board.key()
    cell = strategy.starts[0][0] if strategy.starts else mission.start.cells[0]
    here: State = (cell, mission.start.formation)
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
        there = strategy.outputs[node]
        print(f"step {turn}: the swarm moves: {move_text(here, there)} "
              f"({pursued(mission, strategy.goals[node])})", file=out)
        board.draw(there[0])
        here = there
        options = strategy.admissible(node, entered)
    print("stopped", file=out)
