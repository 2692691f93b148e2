"""The resolved mission: the one value every later stage consumes.

`resolve.py` builds it from the syntax tree after all checks pass. Names are
resolved, defines expanded, regions turned into cell sets, and every
assumption and guarantee classified into its GR(1) class.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from swarmspec.diagnostics import Span
from swarmspec.formula import Formula, Value

Cell = tuple[int, int]
Point = tuple[float, float]

OBSTACLE = "obstacle"
"""Name of the built-in region holding every `#` cell."""


@dataclass(frozen=True)
class Grid:
    """`columns` x `rows` square cells of side `cell_size` metres; (0,0) lower left."""

    columns: int
    rows: int
    cell_size: float
    obstacles: frozenset[Cell]

    def contains(self, cell: Cell) -> bool:
        c, r = cell
        return 0 <= c < self.columns and 0 <= r < self.rows

    def is_free(self, cell: Cell) -> bool:
        return self.contains(cell) and cell not in self.obstacles

    def center(self, cell: Cell) -> Point:
        c, r = cell
        return ((c + 0.5) * self.cell_size, (r + 0.5) * self.cell_size)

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


@dataclass(frozen=True)
class Region:
    name: str
    cells: frozenset[Cell]
    span: Span


@dataclass(frozen=True)
class Formation:
    """One offset per robot relative to the centroid; f_ij = offset_i - offset_j."""

    name: str
    offsets: tuple[Point, ...]
    span: Span

    def displacement(self, i: int, j: int) -> Point:
        (xi, yi), (xj, yj) = self.offsets[i], self.offsets[j]
        return (xi - xj, yi - yj)


@dataclass(frozen=True)
class Input:
    """An environment signal; `domain` is (False, True) for a bool input."""

    name: str
    domain: tuple[Value, ...]
    initial: Value | None
    span: Span

    @property
    def is_bool(self) -> bool:
        return self.domain == (False, True)


@dataclass(frozen=True)
class OnlyRule:
    """Inside `region` only `formations` may be used."""

    formations: tuple[str, ...]
    region: str
    span: Span


@dataclass(frozen=True)
class Start:
    """Initial abstract state: every cell of `cells` must be winning."""

    cells: tuple[Cell, ...]
    formation: str
    span: Span


@dataclass(frozen=True)
class Swarm:
    robots: int
    radius: float
    separation: float
    max_speed: float
    span: Span


@dataclass(frozen=True)
class Control:
    """Parameters of the refinement QP (Sec. III-C of the paper)."""

    settle_time: float = 4.0
    mu: float = 1.5
    goal_tolerance: float = 0.15
    formation_tolerance: float = 0.05
    slack_weight: float = 10.0
    polygon_sides: int = 16
    max_barrier_rate: float = 20.0
    solver: str = "daqp"
    span: Span | None = None


class ClauseKind(enum.Enum):
    INIT = "init"
    SAFETY = "safety"
    LIVENESS = "liveness"


@dataclass(frozen=True)
class Clause:
    """One `assume` or `guarantee`, classified.

    `body` is the formula with the outer `always` / `always eventually`
    removed: a state formula for init and liveness, a formula with at most
    one level of `next` for safety.
    """

    kind: ClauseKind
    body: Formula
    text: str
    span: Span


@dataclass(frozen=True)
class Mission:
    name: str
    file: str
    source_sha256: str
    grid: Grid
    regions: tuple[Region, ...]
    formations: tuple[Formation, ...]
    inputs: tuple[Input, ...]
    only: tuple[OnlyRule, ...]
    start: Start
    swarm: Swarm
    control: Control
    assumptions: tuple[Clause, ...]
    guarantees: tuple[Clause, ...]

    def region(self, name: str) -> Region:
        return next(r for r in self.regions if r.name == name)

    def formation(self, name: str) -> Formation:
        return next(f for f in self.formations if f.name == name)

    def input(self, name: str) -> Input:
        return next(i for i in self.inputs if i.name == name)

    @property
    def formation_names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.formations)

    def qp_params(self) -> dict[str, int | float | str]:
        """The parameters of the refinement QP (keyword arguments of `refine.qp.QpParams`)."""
        s, c = self.swarm, self.control
        return {
            "robots": s.robots,
            "max_speed": s.max_speed,
            "separation": s.separation,
            "radius": s.radius,
            "settle_time": c.settle_time,
            "mu": c.mu,
            "goal_tolerance": c.goal_tolerance,
            "formation_tolerance": c.formation_tolerance,
            "slack_weight": c.slack_weight,
            "polygon_sides": c.polygon_sides,
            "max_barrier_rate": c.max_barrier_rate,
            "solver": c.solver,
        }

    def regions_of(self, cell: Cell) -> tuple[str, ...]:
        """Names of the regions containing `cell`, in declaration order."""
        return tuple(r.name for r in self.regions if cell in r.cells)
