"""Region statements and the region algebra: `cells`, `rect`, names, `|`, `&` and `!`."""

from __future__ import annotations

import functools
import itertools
from collections.abc import Mapping
from dataclasses import dataclass

from swarmspec.diagnostics import Note, error
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.context import Context
from swarmspec.frontend.resolve.grid import all_cells, cell
from swarmspec.limits import MAX_DEFINE_DEPTH
from swarmspec.mission import OBSTACLE, Cell, Grid, Region


@dataclass(frozen=True)
class Regions:
    """Every region of the mission: the built-in obstacle region, the legend's regions, then
    the region statements' (each after the regions it uses)."""

    regions: tuple[Region, ...]

    @functools.cached_property
    def _by_name(self) -> dict[str, Region]:
        return {r.name: r for r in self.regions}

    def __contains__(self, name: str) -> bool:
        return name in self._by_name

    def names(self) -> list[str]:
        return list(self._by_name)

    def cells(self, name: str) -> frozenset[Cell]:
        """The cells of region `name` (none for a name that is not a region)."""
        region = self._by_name.get(name)
        return region.cells if region else frozenset()


def regions(ctx: Context, grid: Grid | None, legend: tuple[Region, ...],
            statements: Mapping[str, sx.RegionStmt]) -> Regions:
    """Evaluate every declared `region` statement; forward references allowed, cycles not."""
    obstacle = Region(OBSTACLE, grid.obstacles if grid else frozenset(), ctx.tree.span)
    known = {r.name: r.cells for r in (obstacle, *legend)}
    algebra = _Algebra(ctx, grid, known, statements)
    for name in statements:
        algebra.statement(name, [])
    evaluated = tuple(Region(name, cells, statements[name].name.span)
                      for name, cells in algebra.done.items())
    return Regions((obstacle, *legend, *evaluated))


class _Algebra:
    """Evaluates region statements to cell sets, each once, in the order they are needed."""

    def __init__(self, ctx: Context, grid: Grid | None, known: dict[str, frozenset[Cell]],
                 statements: Mapping[str, sx.RegionStmt]) -> None:
        self.ctx = ctx
        self.grid = grid
        self.known = known
        self.statements = statements
        self.done: dict[str, frozenset[Cell]] = {}

    def statement(self, name: str, path: list[str]) -> frozenset[Cell]:
        """The cells of region statement `name`, reached through the regions on `path`."""
        if name in self.done:
            return self.done[name]
        stmt = self.statements[name]
        if len(path) >= MAX_DEFINE_DEPTH:
            self.ctx.report_once(error(
                "E213", f"regions refer to regions more than {MAX_DEFINE_DEPTH} levels deep",
                stmt.name.span, notes=[Note(" -> ".join([*path[:3], "...", name]))],
                suggestion="flatten the chain of regions"))
            self.done[name] = frozenset()
            return self.done[name]
        if name in path:
            self.ctx.report(error("E211", f"region '{name}' is defined in terms of itself",
                                  stmt.name.span, notes=[Note(" -> ".join([*path, name]))]))
            self.done[name] = frozenset()
            return self.done[name]
        cells = self.expr(stmt.expr, [*path, name])
        self.done[name] = cells
        return cells

    def expr(self, expr: sx.RegionExpr, path: list[str]) -> frozenset[Cell]:
        if isinstance(expr, sx.RegionCells):
            return frozenset(c for ref in expr.cells
                             if (c := cell(self.ctx, self.grid, ref)) is not None)
        if isinstance(expr, sx.RegionRect):
            return self.rect(expr)
        if isinstance(expr, sx.RegionRef):
            return self.ref(expr.name, path)
        if isinstance(expr, sx.RegionUnion):
            left = self.expr(expr.left, path)
            return left | self.expr(expr.right, path)
        if isinstance(expr, sx.RegionInter):
            left = self.expr(expr.left, path)
            return left & self.expr(expr.right, path)
        return all_cells(self.grid) - self.expr(expr.operand, path)

    def rect(self, expr: sx.RegionRect) -> frozenset[Cell]:
        lo, hi = cell(self.ctx, self.grid, expr.low), cell(self.ctx, self.grid, expr.high)
        if lo is None or hi is None:
            return frozenset()
        return frozenset((c, r) for c in range(min(lo[0], hi[0]), max(lo[0], hi[0]) + 1)
                         for r in range(min(lo[1], hi[1]), max(lo[1], hi[1]) + 1))

    def ref(self, name: sx.Name, path: list[str]) -> frozenset[Cell]:
        if name.text in self.statements:
            return self.statement(name.text, path)
        if name.text in self.known:
            return self.known[name.text]
        self.ctx.unknown(name, "region", itertools.chain(self.known, self.statements))
        return frozenset()
