"""Where every name of a mission is declared and used, read off the syntax tree.

Regions, formations, inputs and defines share one namespace, declared as the resolver does:
the legend's regions first, then the other declarations in file order; a name's first
declaration is the one it refers to. An enumerated input's values are names too (owned by
their input), and the keys of `swarm` and `control` blocks are parameters.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from functools import cached_property

from swarmspec import formula as fm
from swarmspec.diagnostics import Span
from swarmspec.frontend import syntax as sx
from swarmspec.mission import OBSTACLE, Cell

NAMED_KINDS = ("region", "formation", "input", "define")
"""The kinds of name that share the namespace (and that rename and references handle)."""


@dataclass(frozen=True)
class Occurrence:
    """One place a name is written."""

    name: str
    kind: str
    """A `NAMED_KINDS` kind, "value" (of an enumerated input), "param" (a block key), or
    "unknown" (a name declared nowhere)."""
    span: Span
    declaration: bool = False
    owner: str | None = None
    """The input a value belongs to; the block ("swarm", "control") a parameter is in."""

    def contains(self, line: int, column: int) -> bool:
        s = self.span
        return s.line == line and s.column <= column <= s.end_column and s.end_line == line

    @property
    def symbol(self) -> tuple[str, str, str | None]:
        """What the occurrence stands for: occurrences with the same symbol are one name."""
        return self.name, self.kind, self.owner if self.kind == "value" else None


@dataclass(frozen=True)
class CellMark:
    """A cell written in the text: a map glyph or a `(c,r)` cell reference."""

    cell: Cell
    span: Span
    glyph: str | None = None


@dataclass(frozen=True)
class Index:
    tree: sx.File
    occurrences: tuple[Occurrence, ...]
    declared: dict[str, Occurrence] = field(default_factory=dict)
    """Name -> the declaration it refers to (names of the shared namespace)."""

    # Looked up once per request, per name, in files with thousands of names (a 4,096-value
    # input): a scan of every occurrence per look-up made rename quadratic.
    @cached_property
    def _by_line(self) -> dict[int, list[Occurrence]]:
        lines: dict[int, list[Occurrence]] = {}
        for o in self.occurrences:
            lines.setdefault(o.span.line, []).append(o)
        return lines

    @cached_property
    def _by_symbol(self) -> dict[tuple[str, str, str | None], list[Occurrence]]:
        symbols: dict[tuple[str, str, str | None], list[Occurrence]] = {}
        for o in self.occurrences:
            symbols.setdefault(o.symbol, []).append(o)
        return symbols

    def at(self, line: int, column: int) -> Occurrence | None:
        """The name under a 1-based position (its end counts: the cursor after a name)."""
        return next((o for o in self._by_line.get(line, ()) if o.contains(line, column)), None)

    def cell_at(self, line: int, column: int) -> CellMark | None:
        """The map glyph or cell reference under a 1-based position (found when asked: a
        100 x 100 map has 10,000 glyphs, not worth indexing on every keystroke)."""
        return next((c for c in _cells(self.tree, line) if c.span.column <= column
                     < c.span.end_column), None)

    def same_symbol(self, a: Occurrence, b: Occurrence) -> bool:
        return a.symbol == b.symbol

    def references(self, target: Occurrence, *, declarations: bool = True) -> list[Occurrence]:
        """Every occurrence of the symbol `target` is one of, in text order."""
        return [o for o in self._by_symbol.get(target.symbol, ())
                if declarations or not o.declaration]

    def definition(self, target: Occurrence) -> Occurrence | None:
        if target.kind == "value":
            return next((o for o in self._by_symbol.get(target.symbol, ()) if o.declaration),
                        None)
        return self.declared.get(target.name)

    def names(self, *kinds: str) -> list[str]:
        """Declared names of these kinds, in declaration order."""
        return [name for name, o in self.declared.items() if o.kind in kinds]

    @cached_property
    def _values(self) -> dict[str, list[str]]:
        values: dict[str, list[str]] = {}
        for o in self.occurrences:
            if o.kind == "value" and o.declaration and o.owner is not None:
                values.setdefault(o.owner, []).append(o.name)
        return values

    def values(self, input_name: str) -> list[str]:
        """The values of an enumerated input, in declaration order."""
        return list(self._values.get(input_name, ()))


def build(tree: sx.File) -> Index:
    raw = list(_occurrences(tree))
    declared: dict[str, Occurrence] = {}
    for o in sorted((o for o in raw if o.declaration and o.kind in NAMED_KINDS),
                    key=lambda o: (o.owner != "legend", o.span)):
        declared.setdefault(o.name, o)
    resolved = []
    for o in raw:
        if o.kind == "":  # a use: it is whatever the name was declared as
            decl = declared.get(o.name)
            kind = decl.kind if decl else "region" if o.name == OBSTACLE else "unknown"
            o = Occurrence(o.name, kind, o.span)
        elif o.kind in NAMED_KINDS:
            # a second declaration of a name (E201) stands for the first one, as uses do
            o = Occurrence(o.name, declared[o.name].kind, o.span, True)
        resolved.append(o)
    declared = {name: Occurrence(d.name, d.kind, d.span, True) for name, d in declared.items()}
    resolved.sort(key=lambda o: o.span)
    return Index(tree, tuple(resolved), declared)


def _use(name: sx.Name) -> Occurrence:
    return Occurrence(name.text, "", name.span)


def _occurrences(tree: sx.File) -> Iterator[Occurrence]:
    for stmt in tree.statements:
        if isinstance(stmt, sx.LegendStmt):
            # owner "legend" only orders these first, as the resolver declares them first
            yield from (Occurrence(e.region.text, "region", e.region.span, True, "legend")
                        for e in stmt.entries)
        elif isinstance(stmt, sx.RegionStmt):
            yield Occurrence(stmt.name.text, "region", stmt.name.span, True)
            yield from (_use(n) for n in _region_names(stmt.expr))
        elif isinstance(stmt, sx.FormationStmt):
            yield Occurrence(stmt.name.text, "formation", stmt.name.span, True)
        elif isinstance(stmt, sx.InputStmt):
            yield from _input(stmt)
        elif isinstance(stmt, (sx.DefineStmt, sx.ClauseStmt)):
            if isinstance(stmt, sx.DefineStmt):
                yield Occurrence(stmt.name.text, "define", stmt.name.span, True)
            yield from _formula(stmt.formula)
        elif isinstance(stmt, sx.OnlyStmt):
            yield from (_use(n) for n in (*stmt.formations, stmt.region))
        elif isinstance(stmt, sx.StartStmt):
            if isinstance(stmt.where, sx.Name):
                yield _use(stmt.where)
            yield _use(stmt.formation)
        elif isinstance(stmt, sx.BlockStmt):
            yield from (Occurrence(e.key.text, "param", e.key.span, False, stmt.kind)
                        for e in stmt.entries)


def _input(stmt: sx.InputStmt) -> Iterator[Occurrence]:
    name = stmt.name.text
    yield Occurrence(name, "input", stmt.name.span, True)
    for value in stmt.domain or ():
        yield Occurrence(value.text, "value", value.span, True, name)
    if stmt.domain is not None and stmt.initial is not None:
        yield Occurrence(stmt.initial.text, "value", stmt.initial.span, False, name)


def _region_names(expr: sx.RegionExpr) -> Iterator[sx.Name]:
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, sx.RegionRef):
            yield e.name
        elif isinstance(e, (sx.RegionUnion, sx.RegionInter)):
            stack += [e.left, e.right]
        elif isinstance(e, sx.RegionComplement):
            stack.append(e.operand)


def _formula(f: fm.Formula) -> Iterator[Occurrence]:
    for node in fm.walk(f):
        if isinstance(node, fm.Atom):
            yield Occurrence(node.name, "", node.span)
        elif isinstance(node, fm.Compare):
            s = node.span
            yield Occurrence(node.name, "", Span(s.file, s.line, s.column, s.line,
                                                 s.column + len(node.name)))
            yield Occurrence(node.value, "value", node.value_span, False, node.name)


def _cells(tree: sx.File, line: int) -> Iterator[CellMark]:
    """The cells written on `line`."""
    for stmt in tree.statements:
        if not stmt.span.line <= line <= stmt.span.end_line:
            continue
        if isinstance(stmt, sx.MapStmt):
            yield from _map_cells(tree, stmt, line)
        elif isinstance(stmt, sx.RegionStmt):
            yield from (m for ref in _cell_refs(stmt.expr) if (m := _cell(ref)))
        elif isinstance(stmt, sx.StartStmt) and isinstance(stmt.where, sx.CellRef):
            if (mark := _cell(stmt.where)) is not None:
                yield mark


def _map_cells(tree: sx.File, stmt: sx.MapStmt, line: int) -> Iterator[CellMark]:
    workspace = next((s for s in tree.statements if isinstance(s, sx.WorkspaceStmt)), None)
    rows = int(workspace.rows.value) if workspace and workspace.rows.value.is_integer() \
        else len(stmt.rows)
    for k, row in enumerate(stmt.rows):
        if row.span.line == line:
            yield from (CellMark((c, rows - 1 - k), row.glyph_span(c), glyph)
                        for c, glyph in enumerate(row.glyphs))


def _cell(ref: sx.CellRef) -> CellMark | None:
    c, r = ref.column.value, ref.row.value
    if not (c.is_integer() and r.is_integer()):  # E406 says so; inf included
        return None
    return CellMark((int(c), int(r)), ref.span)


def _cell_refs(expr: sx.RegionExpr) -> Iterator[sx.CellRef]:
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, sx.RegionCells):
            yield from e.cells
        elif isinstance(e, sx.RegionRect):
            yield from (e.low, e.high)
        elif isinstance(e, (sx.RegionUnion, sx.RegionInter)):
            stack += [e.left, e.right]
        elif isinstance(e, sx.RegionComplement):
            stack.append(e.operand)
