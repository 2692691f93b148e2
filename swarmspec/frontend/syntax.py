"""The syntax tree of a .swarm file, as written: nothing resolved yet.

Each node is a frozen dataclass with a `span`. Formulas use the nodes of
`swarmspec.formula`. The parser (`frontend/parser/builder.py`) builds these; the
resolver (`frontend/resolve`) turns them into a `Mission`.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmspec.diagnostics import Span
from swarmspec.formula import Formula


@dataclass(frozen=True)
class Name:
    text: str
    span: Span


@dataclass(frozen=True)
class Number:
    """A numeric literal; `text` is kept so messages quote what the user wrote."""

    value: float
    text: str
    span: Span

    @property
    def is_integer(self) -> bool:
        return all(ch not in self.text for ch in ".eE")


@dataclass(frozen=True)
class Glyph:
    char: str
    span: Span


@dataclass(frozen=True)
class CellRef:
    column: Number
    row: Number
    span: Span


@dataclass(frozen=True)
class PointLit:
    x: Number
    y: Number
    span: Span


# --- statements -------------------------------------------------------------

@dataclass(frozen=True)
class MissionStmt:
    name: Name
    span: Span


@dataclass(frozen=True)
class WorkspaceStmt:
    columns: Number
    rows: Number
    cell_size: Number
    span: Span


@dataclass(frozen=True)
class MapRow:
    """One text row of the map: its glyphs and the 1-based column of each."""

    glyphs: str
    columns: tuple[int, ...]
    span: Span

    def glyph_span(self, index: int) -> Span:
        column = self.columns[index]
        return Span(self.span.file, self.span.line, column, self.span.line, column + 1)


@dataclass(frozen=True)
class MapStmt:
    rows: tuple[MapRow, ...]
    span: Span


@dataclass(frozen=True)
class LegendEntry:
    glyph: Glyph
    region: Name
    span: Span


@dataclass(frozen=True)
class LegendStmt:
    entries: tuple[LegendEntry, ...]
    span: Span


@dataclass(frozen=True)
class RegionCells:
    cells: tuple[CellRef, ...]
    span: Span


@dataclass(frozen=True)
class RegionRect:
    low: CellRef
    high: CellRef
    span: Span


@dataclass(frozen=True)
class RegionRef:
    name: Name
    span: Span


@dataclass(frozen=True)
class RegionUnion:
    left: RegionExpr
    right: RegionExpr
    span: Span


@dataclass(frozen=True)
class RegionInter:
    left: RegionExpr
    right: RegionExpr
    span: Span


@dataclass(frozen=True)
class RegionComplement:
    operand: RegionExpr
    span: Span


RegionExpr = (RegionCells | RegionRect | RegionRef | RegionUnion | RegionInter
              | RegionComplement)


@dataclass(frozen=True)
class RegionStmt:
    name: Name
    expr: RegionExpr
    span: Span


@dataclass(frozen=True)
class BlockEntry:
    """`key value` inside `swarm ... end` or `control ... end`."""

    key: Name
    value: Number | Name
    span: Span


@dataclass(frozen=True)
class BlockStmt:
    kind: str  # "swarm" or "control"
    entries: tuple[BlockEntry, ...]
    span: Span


@dataclass(frozen=True)
class FormationStmt:
    name: Name
    offsets: tuple[PointLit, ...]
    span: Span


@dataclass(frozen=True)
class OnlyStmt:
    formations: tuple[Name, ...]
    region: Name
    span: Span


@dataclass(frozen=True)
class InputStmt:
    """`domain` is None for bool, else the enumerated values."""

    name: Name
    domain: tuple[Name, ...] | None
    initial: Name | None
    span: Span


@dataclass(frozen=True)
class DefineStmt:
    name: Name
    formula: Formula
    span: Span


@dataclass(frozen=True)
class StartStmt:
    where: Name | CellRef
    formation: Name
    span: Span


@dataclass(frozen=True)
class ClauseStmt:
    """`assume F` (role "assume") or `guarantee F` (role "guarantee")."""

    role: str
    formula: Formula
    span: Span


@dataclass(frozen=True)
class BrokenStmt:
    """A statement with a syntax error, blanked out so that the rest of the file could be read.

    Only in the tree `parse` recovers (`ParseResult.recovered`): the resolver uses it to stay
    quiet about what the broken text would have declared or given."""

    keyword: str | None
    """The statement keyword it starts with (or a close misspelling of), or for a line inside
    a block, the block key (`robots`); None if the first word looks like neither."""
    names: tuple[str, ...]
    """The names it seems to declare (the second word; a legend's region names)."""
    span: Span


Statement = (
    MissionStmt | WorkspaceStmt | MapStmt | LegendStmt | RegionStmt | BlockStmt | FormationStmt
    | OnlyStmt | InputStmt | DefineStmt | StartStmt | ClauseStmt | BrokenStmt
)


@dataclass(frozen=True)
class File:
    statements: tuple[Statement, ...]
    span: Span
