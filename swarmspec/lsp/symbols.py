"""Document symbols: the outline of a mission, one entry per statement, blocks with their
entries."""

from __future__ import annotations

from lsprotocol import types

from swarmspec.diagnostics import Span
from swarmspec.frontend import syntax as sx
from swarmspec.lsp.convert import Positions

K = types.SymbolKind


def outline(tree: sx.File, at: Positions) -> list[types.DocumentSymbol]:
    return [symbol for stmt in tree.statements if (symbol := _statement(stmt, at)) is not None]


def _symbol(name: str, kind: types.SymbolKind, span: Span, at: Positions,
            selection: Span | None = None, detail: str | None = None,
            children: list[types.DocumentSymbol] | None = None) -> types.DocumentSymbol:
    return types.DocumentSymbol(name=name or "?", kind=kind, range=at.range(span),
                                selection_range=at.range(selection or span), detail=detail,
                                children=children)


def _statement(stmt: sx.Statement, at: Positions) -> types.DocumentSymbol | None:
    if isinstance(stmt, sx.MissionStmt):
        return _symbol(stmt.name.text, K.Module, stmt.span, at, stmt.name.span, "mission")
    if isinstance(stmt, sx.WorkspaceStmt):
        return _symbol("workspace", K.Object, stmt.span, at, detail=(
            f"{stmt.columns.text} x {stmt.rows.text} cells of {stmt.cell_size.text} m"))
    if isinstance(stmt, sx.MapStmt):
        return _symbol("map", K.Array, stmt.span, at, detail=f"{len(stmt.rows)} rows")
    if isinstance(stmt, sx.LegendStmt):
        return _symbol("legend", K.Namespace, stmt.span, at, children=[
            _symbol(e.region.text, K.Struct, e.span, at, e.region.span, f"region, glyph "
                    f"{e.glyph.char}") for e in stmt.entries])
    if isinstance(stmt, sx.RegionStmt):
        return _symbol(stmt.name.text, K.Struct, stmt.span, at, stmt.name.span, "region")
    if isinstance(stmt, sx.BlockStmt):
        return _symbol(stmt.kind, K.Object, stmt.span, at, children=[
            _symbol(e.key.text, K.Property, e.span, at, e.key.span, e.value.text)
            for e in stmt.entries])
    if isinstance(stmt, sx.FormationStmt):
        return _symbol(stmt.name.text, K.Class, stmt.span, at, stmt.name.span,
                       f"formation of {len(stmt.offsets)}")
    if isinstance(stmt, sx.InputStmt):
        values = [_symbol(v.text, K.EnumMember, v.span, at) for v in stmt.domain or ()]
        return _symbol(stmt.name.text, K.Boolean if stmt.domain is None else K.Enum, stmt.span,
                       at, stmt.name.span, "input", values or None)
    if isinstance(stmt, sx.DefineStmt):
        return _symbol(stmt.name.text, K.Function, stmt.span, at, stmt.name.span, "define")
    if isinstance(stmt, sx.StartStmt):
        return _symbol("start", K.Event, stmt.span, at)
    if isinstance(stmt, sx.OnlyStmt):
        return _symbol(f"only in {stmt.region.text}", K.Key, stmt.span, at, stmt.region.span)
    if isinstance(stmt, sx.ClauseStmt):
        s = stmt.formula.span
        text = at.lines[s.line - 1][s.column - 1:s.end_column - 1] if s.line == s.end_line \
            else ""
        return _symbol(stmt.role, K.Interface, stmt.span, at, detail=text)
    return None
