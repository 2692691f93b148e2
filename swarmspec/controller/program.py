"""What the controller runs: the workspace, the formations and the strategy, as plain data.

`Workspace` is the one description of the grid (cells, centres, free space, boxes) used by the
mission model, the abstraction, the feasibility stage and the controller. `Program` adds the
formations, the strategy tables and the QP parameters of one mission.

Self-contained (standard library and numpy): embedded verbatim in every generated module.
"""

import itertools
import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any, Self

import numpy as np

NOT_ADMISSIBLE = -1
"""Where the strategy leads for inputs that break a safety assumption."""

OBSTACLE_REGION = "obstacle"
"""The mission's built-in region holding every `#` cell of its map: the controller reads the
workspace's obstacles from it."""

ENTERED, NEW = 0, 1
"""What a choice tests: the inputs its node was entered with, or the new inputs."""

Choice = tuple[int, int, tuple[int, ...]]
"""(input index, ENTERED or NEW, one reference per value of that input's domain)."""

EPS = 1e-9
"""Metres by which a box may overlap a cell and still count as only touching it (so that
0.45 + 0.05 == 0.5 is touching)."""

PLACEMENT_TOLERANCE = 1e-3
"""Metres a robot's disc may reach into an obstacle or past the workspace edge, or two robots
come closer than `separation`, when positions are handed to the controller (measurements are
not exact; the monitor judges runs with the same margin)."""

# -- the types every stage passes on (defined here only: this file is embedded verbatim) ----
Cell = tuple[int, int]
"""A grid cell (column, row); (0, 0) is the lower-left one."""
State = tuple[Cell, str]
"""An abstract state of the DFTS: (cell, formation name)."""
Edge = tuple[State, State]
"""An abstract move a -> b of the DFTS (a formation switch when the names differ)."""
StateKey = tuple[int, int, int]
"""An abstract state as indices: (formation index, column, row)."""
Valuation = tuple[int, ...]
"""Input values as indices into the inputs' domains, in input order."""
Box = tuple[float, float, float, float]
"""An axis-aligned box (xmin, ymin, xmax, ymax) in metres."""


class QpMode(IntEnum):
    """What one control step was; the value is the step's code in run records (here, not in
    runtime.py, so that `record` reads it without loading the QP)."""

    CERTIFIED = 0
    """The QP under its fixed-time certificate (delta1 <= 0)."""
    UNCERTIFIED = 1
    """The QP without the certificate."""
    FALLBACK = 2
    """The safety fallback (the QP itself failed)."""
    STOP = 3
    """A stop (u = 0): neither the QP nor the fallback gave a valid command."""

    @property
    def label(self) -> str:
        """The mode's name in run records and `QP_MODES`."""
        return self.name.lower()

    @property
    def counter(self) -> str:
        """The key of `Controller.stats` that counts the steps in this mode."""
        return {QpMode.FALLBACK: "fallbacks", QpMode.STOP: "qp_failures"}.get(self, self.label)


QP_MODES = tuple(mode.label for mode in QpMode)
"""The modes' names, indexed by their codes."""


def disc_bounds(points: np.ndarray, radius: float) -> Box:
    """Bounding box of discs of `radius` centred at `points` (n, 2)."""
    lo = points.min(axis=0) - radius
    hi = points.max(axis=0) + radius
    return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))


def cells_overlapping(box: Box, cell_size: float) -> tuple[range, range]:
    """Columns and rows of the cells whose interior meets the box's interior (cell (0, 0) has
    its lower-left corner at the origin); overlaps up to EPS count as touching."""
    x0, y0, x1, y1 = box
    return (range(math.floor((x0 + EPS) / cell_size), math.ceil((x1 - EPS) / cell_size)),
            range(math.floor((y0 + EPS) / cell_size), math.ceil((y1 - EPS) / cell_size)))


@dataclass(frozen=True)
class Workspace:
    """`columns` x `rows` square cells of side `cell_size` metres; (0, 0) lower left."""

    columns: int
    rows: int
    cell_size: float
    obstacles: frozenset[Cell]

    def contains(self, cell: Cell) -> bool:
        c, r = cell
        return 0 <= c < self.columns and 0 <= r < self.rows

    def is_free(self, cell: Cell) -> bool:
        """Inside the grid and not an obstacle."""
        return self.contains(cell) and cell not in self.obstacles

    def center(self, cell: Cell) -> tuple[float, float]:
        c, r = cell
        return ((c + 0.5) * self.cell_size, (r + 0.5) * self.cell_size)

    def place(self, cell: Cell, offsets: object) -> np.ndarray:
        """Robot positions (r, 2) of a formation with these offsets centred on `cell`."""
        points: np.ndarray = np.asarray(self.center(cell)) + np.asarray(offsets, dtype=float)
        return points

    def cell_of(self, point: tuple[float, float] | np.ndarray) -> Cell:
        """The cell containing `point`."""
        return (math.floor(point[0] / self.cell_size), math.floor(point[1] / self.cell_size))

    def free_cells(self) -> list[Cell]:
        """Free cells in row-major order from the lower-left corner."""
        return [(c, r) for r in range(self.rows) for c in range(self.columns)
                if (c, r) not in self.obstacles]

    @property
    def width(self) -> float:
        return self.columns * self.cell_size

    @property
    def height(self) -> float:
        return self.rows * self.cell_size

    def blocked_cells(self, box: Box) -> list[Cell]:
        """Cells overlapping `box` that are obstacles or outside the grid."""
        columns, rows = cells_overlapping(box, self.cell_size)
        return [(c, r) for c in columns for r in rows if not self.is_free((c, r))]

    def disc_problem(self, point: np.ndarray, radius: float) -> str | None:
        """Why a robot's disc at `point` is not in free space (it leaves the workspace or
        overlaps an obstacle cell by more than PLACEMENT_TOLERANCE), or None."""
        x, y = float(point[0]), float(point[1])
        c, r = self.cell_of((x, y))
        if not self.contains((c, r)):
            return "leaves the workspace"
        if (c, r) in self.obstacles:
            return f"is inside obstacle cell ({c}, {r})"
        reach = max(radius - PLACEMENT_TOLERANCE, 0.0)
        for c, r in self.blocked_cells((x - reach, y - reach, x + reach, y + reach)):
            s = self.cell_size
            dx = max(c * s - x, 0.0, x - (c + 1) * s)
            dy = max(r * s - y, 0.0, y - (r + 1) * s)
            if math.hypot(dx, dy) < reach:
                return ("leaves the workspace" if not self.contains((c, r))
                        else f"overlaps obstacle cell ({c}, {r})")
        return None

    def grow_box(self, box: Box, limit: float) -> Box:
        """Push each side of an obstacle-free box out by up to `limit` metres, in the order
        left, right, down, up, stopping at obstacle cells and the workspace edge."""
        x0, y0, x1, y1 = box
        s, blocked = self.cell_size, self.blocked_cells
        x0 = max([x0 - limit, *[(c + 1) * s for c, _ in blocked((x0 - limit, y0, x0, y1))]])
        x1 = min([x1 + limit, *[c * s for c, _ in blocked((x1, y0, x1 + limit, y1))]])
        y0 = max([y0 - limit, *[(r + 1) * s for _, r in blocked((x0, y0 - limit, x1, y0))]])
        y1 = min([y1 + limit, *[r * s for _, r in blocked((x0, y1, x1, y1 + limit))]])
        return (x0, y0, x1, y1)

    def move_box(self, points: np.ndarray, radius: float, grow: bool = True) -> Box:
        """The box the QP keeps robot centres in while the swarm moves between two nominal
        configurations; `points` (n, 2) holds the robots' positions at both ends.

        It is the bounding box of every robot's disc at both ends, grown by up to one cell on
        each side into free space (unless `grow` is False), then shrunk by `radius`. The
        transition system has a move only if that bounding box is obstacle-free
        (docs/semantics.md), so the nominal positions at both ends always lie inside."""
        x0, y0, x1, y1 = disc_bounds(points, radius)
        if grow:
            x0, y0, x1, y1 = self.grow_box((x0, y0, x1, y1), self.cell_size)
        return (x0 + radius, y0 + radius, x1 - radius, y1 - radius)


# -- references: a node (>= 0), NOT_ADMISSIBLE, or choice k written as -2 - k ------------
# The encoding is data in every generated module's tables; these two functions are the only
# code that writes and reads it.
def choice_ref(index: int) -> int:
    """The reference to choice `index`: references below NOT_ADMISSIBLE are choices."""
    return NOT_ADMISSIBLE - 1 - index


def choice_index(ref: int) -> int | None:
    """The choice `ref` stands for (the inverse of choice_ref), or None when it is a node or
    NOT_ADMISSIBLE."""
    return NOT_ADMISSIBLE - 1 - ref if ref < NOT_ADMISSIBLE else None


def follow(choices: tuple[Choice, ...], ref: int, entered: Valuation | None,
           valuation: Valuation) -> int:
    """The node a reference leads to (or NOT_ADMISSIBLE), reading the inputs each choice
    on the way tests."""
    while (index := choice_index(ref)) is not None:
        k, when, children = choices[index]
        source = valuation if when == NEW or entered is None else entered
        ref = children[source[k]]
    return ref


def admissible(choices: tuple[Choice, ...], ref: int, entered: Valuation | None,
               domains: tuple[tuple[object, ...], ...]) -> list[Valuation]:
    """Every valuation of the new inputs that `ref` does not send to NOT_ADMISSIBLE, in
    the order of the domains' product."""
    found: list[Valuation] = []

    def walk(ref: int, fixed: dict[int, int]) -> None:
        if ref == NOT_ADMISSIBLE:
            return
        index = choice_index(ref)
        if index is None:  # a node: every input not fixed on the way may take any value
            free = [range(len(d)) if k not in fixed else (fixed[k],)
                    for k, d in enumerate(domains)]
            found.extend(itertools.product(*free))
            return
        k, when, children = choices[index]
        if when == ENTERED and entered is not None:
            walk(children[entered[k]], fixed)
            return
        for value, child in enumerate(children):
            if fixed.get(k, value) == value:
                walk(child, {**fixed, k: value})

    walk(ref, {})
    return sorted(set(found))


Expr = tuple[Any, ...]
"""A clause body as nested tuples (written by `codegen.render.expression`): ("const", b),
("region", name), ("formation", name), ("input", name), ("eq", input, value), ("not", e),
("and" | "or" | "implies" | "iff", a, b), ("next", e)."""


@dataclass(frozen=True)
class Assumption:
    """One assumption of the mission, to say which one inputs break: an `assume` (or an
    input's declared initial value, as an "init" one) with the place it is written."""

    kind: str
    """"init" (checked on the initial inputs) or "safety" (on every new input values)."""
    text: str
    where: str
    """FILE:LINE:COLUMN of the clause in the .swarm file."""
    body: Expr

    @classmethod
    def of(cls, row: Sequence[Any]) -> Self:
        """From a row `(kind, text, where, body)` of a module's `ASSUMPTIONS`."""
        kind, text, where, body = row
        return cls(kind, text, where, body)


def holds(expr: Expr, regions: Mapping[str, frozenset[Cell]], state: State,
          now: Mapping[str, object], new: Mapping[str, object] | None) -> bool:
    """Truth of an assumption's body in abstract state `state` with the inputs `now`, `next`
    reading the inputs `new` (an assumption's `next` applies to inputs only)."""
    op = expr[0]
    if op == "const":
        return bool(expr[1])
    if op == "region":
        return state[0] in regions.get(expr[1], frozenset())
    if op == "formation":
        return bool(state[1] == expr[1])
    if op == "input":
        return bool(now[expr[1]])
    if op == "eq":
        return bool(now[expr[1]] == expr[2])
    if op == "not":
        return not holds(expr[1], regions, state, now, new)
    if op == "next":
        return holds(expr[1], regions, state, now if new is None else new, None)
    a = holds(expr[1], regions, state, now, new)
    b = holds(expr[2], regions, state, now, new)
    return {"and": a and b, "or": a or b, "implies": (not a) or b, "iff": a == b}[op]


@dataclass(frozen=True)
class Program:
    """Everything the controller needs, as plain literals.

    Cells are (column, row); a node's output is (column, row, formation index).
    The strategy is a Mealy machine whose moves read the inputs through shared
    decision tables, so it never lists every input valuation: a *reference* is a
    node (>= 0), NOT_ADMISSIBLE, or a choice (`choice_ref`) that tests one input,
    either as the node was entered with it or as it is now, and continues with
    the reference for that input's value. `moves[node]` is where the node goes
    once the swarm has reached it; `starts` holds (column, row, reference) per
    start cell, over the initial inputs.
    """

    name: str
    workspace: Workspace
    formation_names: tuple[str, ...]
    formation_offsets: tuple[tuple[tuple[float, float], ...], ...]
    input_names: tuple[str, ...]
    input_domains: tuple[tuple[object, ...], ...]
    outputs: tuple[tuple[int, int, int], ...]
    moves: tuple[int, ...]
    choices: tuple[Choice, ...]
    starts: tuple[tuple[int, int, int], ...]
    start_cells: tuple[Cell, ...]
    start_formation: int
    qp: Mapping[str, Any]
    """Keyword arguments of `QpParams`."""
    assumptions: tuple[Assumption, ...] = ()
    """The assumptions, to name the one that inputs break (none: "an assumption")."""
    regions: Mapping[str, frozenset[Cell]] = field(default_factory=dict)
    """Region name -> its cells (what the assumptions' region atoms read)."""

    @classmethod
    def from_mission(cls, mission: Mapping[str, Any], *, outputs: tuple[tuple[int, int, int], ...],
                     moves: tuple[int, ...], choices: tuple[Choice, ...],
                     starts: tuple[tuple[int, int, int], ...],
                     assumptions: Sequence[Sequence[Any]] = ()) -> Self:
        """The program of a generated module: its `MISSION` dict (the controller contract's),
        the strategy tables, which number formations and inputs in MISSION's order, and its
        `ASSUMPTIONS` rows."""
        columns, rows, cell_size = mission["grid"]
        formations, inputs, start = mission["formations"], mission["inputs"], mission["start"]
        obstacles = frozenset(_cells(mission["regions"][OBSTACLE_REGION]))
        names = tuple(formations)
        return cls(name=mission["name"], workspace=Workspace(columns, rows, cell_size, obstacles),
                   formation_names=names,
                   formation_offsets=tuple(tuple(map(tuple, f)) for f in formations.values()),
                   input_names=tuple(inputs), input_domains=tuple(map(tuple, inputs.values())),
                   outputs=outputs, moves=moves, choices=choices, starts=starts,
                   start_cells=_cells(start["cells"]),
                   start_formation=names.index(start["formation"]), qp=mission["params"],
                   assumptions=tuple(Assumption.of(row) for row in assumptions),
                   regions={name: frozenset(_cells(cells))
                            for name, cells in mission["regions"].items()})

    def offsets(self, formation: str) -> np.ndarray:
        return np.asarray(self.formation_offsets[self.formation_names.index(formation)],
                          dtype=float)

    def nominal(self, state: State) -> np.ndarray:
        """Robot positions (r, 2) of abstract state (cell, formation): centre plus offsets."""
        cell, formation = state
        return self.workspace.place(cell, self.offsets(formation))

    def output(self, node: int) -> State:
        c, r, f = self.outputs[node]
        return ((c, r), self.formation_names[f])

    # -- the strategy ---------------------------------------------------------------
    def start_ref(self, cell: Cell) -> int:
        return next((ref for c, r, ref in self.starts if (c, r) == cell), NOT_ADMISSIBLE)

    def initial_node(self, cell: Cell, valuation: Valuation) -> int | None:
        """The node to start in from `cell` with these initial inputs (None: they break an
        initial assumption)."""
        node = follow(self.choices, self.start_ref(cell), None, valuation)
        return None if node == NOT_ADMISSIBLE else node

    def next_node(self, node: int, entered: Valuation, valuation: Valuation) -> int:
        """The successor of `node` (entered with `entered`) for the new inputs, or
        NOT_ADMISSIBLE."""
        return follow(self.choices, self.moves[node], entered, valuation)

    def admissible(self, node: int | None, entered: Valuation | None,
                   cell: Cell | None = None) -> list[Valuation]:
        """The new inputs with a successor: of `node`, or at the start in `cell` if None."""
        if node is None:
            ref = NOT_ADMISSIBLE if cell is None else self.start_ref(cell)
        else:
            ref = self.moves[node]
        return admissible(self.choices, ref, None if node is None else entered,
                          self.input_domains)

    def broken(self, state: State, entered: Valuation | None, valuation: Valuation) -> str:
        """Which assumption the new inputs `valuation` break in `state` (entered with
        `entered`; None: they are the initial inputs), quoted with where it is written."""
        new = self.values(valuation)
        kind, now, nxt = ("init", new, None) if entered is None else \
            ("safety", self.values(entered), new)
        for a in self.assumptions:
            if a.kind == kind and not holds(a.body, self.regions, state, now, nxt):
                return f"the assumption '{a.text}' ({a.where})"
        return "an assumption"

    def values(self, valuation: Valuation) -> dict[str, object]:
        """Input name -> value."""
        return {name: domain[v] for name, domain, v
                in zip(self.input_names, self.input_domains, valuation, strict=True)}

    # -- every valuation, for tools that list them (2^k of them for k bool inputs) -------
    @property
    def valuations(self) -> tuple[tuple[object, ...], ...]:
        """Every combination of input values, in the order of the domains' product."""
        return tuple(itertools.product(*self.input_domains))

    @property
    def initial(self) -> tuple[tuple[int, int, int, int], ...]:
        """(column, row, index into `valuations`, node) for every admissible start."""
        return tuple((c, r, v, node) for c, r, _ in self.starts
                     for v, node in _enumerate_nodes(self, (c, r)))


def _cells(pairs: Iterable[Sequence[int]]) -> tuple[Cell, ...]:
    """Cells from the [column, row] lists of a `MISSION` dict."""
    return tuple((c, r) for c, r in pairs)


def _enumerate_nodes(program: Program, cell: Cell) -> Iterator[tuple[int, int]]:
    sizes = [len(d) for d in program.input_domains]
    for v, valuation in enumerate(itertools.product(*(range(n) for n in sizes))):
        node = program.initial_node(cell, valuation)
        if node is not None:
            yield v, node
