"""The resolved mission: the one value every later stage consumes.

The resolver (`frontend/resolve`) builds it from the syntax tree after all
checks pass. Names are resolved, defines expanded, regions turned into cell
sets, and every assumption and guarantee classified into its GR(1) class.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from swarmspec.controller.params import QpParams as QpParams
from swarmspec.controller.params import mission_params
from swarmspec.controller.program import OBSTACLE_REGION, Workspace
from swarmspec.controller.program import Cell as Cell
from swarmspec.diagnostics import Span
from swarmspec.formula import Formula, Value

Point = tuple[float, float]

Grid = Workspace
"""The mission's grid: the controller's `Workspace`, so the two can never disagree."""

OBSTACLE = OBSTACLE_REGION
"""Name of the built-in region holding every `#` cell (the generated controller reads the
map's obstacles from it)."""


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
    params: QpParams
    """The swarm and control blocks (defaults filled in)."""
    param_spans: tuple[tuple[str, Span], ...]
    """Where each parameter the file sets is written (key, span of its line)."""
    swarm_span: Span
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

    def qp_params(self) -> dict[str, object]:
        """The parameters the mission file sets: keyword arguments of `QpParams`."""
        return mission_params(self.params)

    def param_span(self, key: str) -> Span | None:
        """Where `key` is set in the file (None: it takes its default)."""
        return next((span for k, span in self.param_spans if k == key), None)

    def regions_of(self, cell: Cell) -> tuple[str, ...]:
        """Names of the regions containing `cell`, in declaration order."""
        return tuple(r.name for r in self.regions if cell in r.cells)
