"""The workspace, the map drawn on it, the legend's regions, and cells written `(c, r)`."""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator
from dataclasses import replace

from swarmspec.diagnostics import Note, Span, error, warning
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.context import Context
from swarmspec.limits import MAX_CELL_SIZE, MAX_CELLS, MIN_CELL_SIZE
from swarmspec.mission import Cell, Grid, Region

_OBSTACLE = re.compile("#")
_SPECIAL_GLYPH = re.compile(r"[^.#]")


def workspace(ctx: Context) -> tuple[Grid | None, sx.MapStmt | None]:
    """The grid (None if the workspace is missing or wrong) and, if there is one, its map."""
    ws = ctx.single(sx.WorkspaceStmt, "workspace")
    mp = ctx.single(sx.MapStmt, "map")
    if ws is None:
        if ctx.broke("workspace"):
            return None, None
        ctx.report(error("E101", "the mission has no 'workspace' statement",
                         Span.point(ctx.file, 1, 1),
                         suggestion="add e.g. 'workspace 5 x 5 cell 1.0' "
                                    "(columns x rows, metres per cell)"))
        return None, None
    size = _grid_size(ctx, ws)
    if size is None:
        return None, None
    columns, rows, cell_size = size
    if mp is not None:
        mp = _without_comments(ctx, mp, columns)
    obstacles = _map_obstacles(ctx, mp, columns, rows) if mp else frozenset()
    return Grid(columns, rows, cell_size, obstacles), mp


def _grid_size(ctx: Context, ws: sx.WorkspaceStmt) -> tuple[int, int, float] | None:
    """Columns, rows and cell size, or None (with errors) if any is wrong or the grid too big."""
    columns = ctx.number(ws.columns, "the number of columns", integer=True)
    rows = ctx.number(ws.rows, "the number of rows", integer=True)
    size = ctx.number(ws.cell_size, "the cell size")
    ok = True
    for value, node, what in ((columns, ws.columns, "columns"), (rows, ws.rows, "rows"),
                              (size, ws.cell_size, "the cell size")):
        if value is not None and value <= 0:
            ctx.report(error("E305", f"{what} must be positive, not {node.text}", node.span))
            ok = False
    if columns is None or rows is None or size is None or not ok:
        return None
    if not MIN_CELL_SIZE <= size <= MAX_CELL_SIZE:
        ctx.report(error("E309", f"the cell size must be between {MIN_CELL_SIZE:g} and "
                                 f"{MAX_CELL_SIZE:g} m, not {ws.cell_size.text}",
                         ws.cell_size.span,
                         suggestion="the cell size is in metres; robot sizes, offsets and "
                                    "tolerances are measured against it"))
        return None
    cells = int(columns) * int(rows)  # exact: 1e300 x 1e10 overflows a float
    if cells > MAX_CELLS:
        many = f"{cells:,}" if cells < 10**15 else f"more than 10^{len(str(cells)) - 1}"
        ctx.report(error("E306", f"a {ws.columns.text} x {ws.rows.text} grid has {many} cells; "
                                 f"the limit is {MAX_CELLS:,}",
                         ws.span, suggestion="use larger cells"))
        return None
    return int(columns), int(rows), float(size)


COMMENT_LIKE = re.compile(r"#[ \t]+\S\S")
"""`# the goal`: a hash, a space, a word; glyphs are single characters, so no row has it."""


def _without_comments(ctx: Context, mp: sx.MapStmt, columns: int) -> sx.MapStmt:
    """The map with what looks like a trailing comment cut off each row too wide (one E301
    saying so, instead of a width error and an unknown glyph for each of its letters)."""
    lines = ctx.source_text.split("\n")
    rows = []
    for row in mp.rows:
        text = lines[row.span.line - 1] if row.span.line <= len(lines) else ""
        found = COMMENT_LIKE.search(text, row.columns[0] - 1)
        if len(row.glyphs) <= columns or found is None:
            rows.append(row)
            continue
        keep = sum(column <= found.start() for column in row.columns)
        span = Span(row.span.file, row.span.line, found.start() + 1, row.span.line,
                    len(text.rstrip()) + 1)
        ctx.report(error("E301", "a map row cannot hold a comment: inside a map '#' is an "
                                 "obstacle, so this is read as more glyphs", span,
                         suggestion="put the comment on the 'map' line or after 'end'"))
        if keep:  # else the whole line is a comment: not a row at all
            rows.append(sx.MapRow(row.glyphs[:keep], row.columns[:keep],
                                  replace(row.span, end_column=row.columns[keep - 1] + 1)))
    return replace(mp, rows=tuple(rows))


def _rows(mp: sx.MapStmt) -> Iterator[tuple[int, sx.MapRow]]:
    """Each map row with its grid row number: the top text row is the highest grid row."""
    for k, row in enumerate(mp.rows):
        yield len(mp.rows) - 1 - k, row


def _map_obstacles(ctx: Context, mp: sx.MapStmt, columns: int, rows: int) -> frozenset[Cell]:
    if len(mp.rows) != rows:
        ctx.report(error("E302", f"the map has {len(mp.rows)} rows but the workspace has "
                                 f"{rows}", mp.span,
                         suggestion="give one text row per grid row, top row first"))
    obstacles: set[Cell] = set()
    for r, row in _rows(mp):
        if len(row.glyphs) != columns:
            ctx.report(error("E301", f"map row has {len(row.glyphs)} cells but the "
                                     f"workspace has {columns} columns", row.span))
        obstacles.update((m.start(), r) for m in _OBSTACLE.finditer(row.glyphs))
    return frozenset(obstacles)


def legend_regions(ctx: Context, grid: Grid | None, mp: sx.MapStmt | None) -> tuple[Region, ...]:
    """The regions the legend declares, with the cells their glyphs mark on the map."""
    legend = ctx.single(sx.LegendStmt, "legend")
    glyphs = _legend_glyphs(ctx, legend.entries if legend else ())
    spans = _declare_legend_regions(ctx, glyphs.values())
    cells: dict[str, set[Cell]] = {name: set() for name in spans}
    if mp is not None and grid is not None:
        _paint(ctx, mp, glyphs, cells)
    return tuple(Region(name, frozenset(cells[name]), span) for name, span in spans.items())


def _legend_glyphs(ctx: Context, entries: tuple[sx.LegendEntry, ...]) -> dict[str, sx.LegendEntry]:
    """Glyph -> its legend entry, for the glyphs that may stand for a region."""
    found: dict[str, sx.LegendEntry] = {}
    for entry in entries:
        glyph = entry.glyph
        if len(glyph.char) != 1 or glyph.char in ".#":
            why = ("must be a single character" if len(glyph.char) != 1
                   else f"already means {'free space' if glyph.char == '.' else 'obstacle'}")
            ctx.report(error("E307", f"legend glyph '{glyph.char}' {why}", glyph.span))
            continue
        if glyph.char in found:
            ctx.report(error("E308", f"glyph '{glyph.char}' is given twice in the legend",
                             glyph.span, notes=[Note("first given here", found[glyph.char].span)]))
            continue
        found[glyph.char] = entry
    return found


def _declare_legend_regions(ctx: Context, entries: Iterable[sx.LegendEntry]) -> dict[str, Span]:
    """Region name -> where the legend first names it (several glyphs may share a region)."""
    spans: dict[str, Span] = {}
    for entry in entries:
        if entry.region.text not in spans and ctx.declare(entry.region, "region"):
            spans[entry.region.text] = entry.region.span
    return spans


def _paint(ctx: Context, mp: sx.MapStmt, glyphs: dict[str, sx.LegendEntry],
           cells: dict[str, set[Cell]]) -> None:
    """Add each cell of the map to its glyph's region; report glyphs the legend lacks or the map
    does not use."""
    region_of = {g: e.region.text for g, e in glyphs.items() if e.region.text in cells}
    used: set[str] = set()
    unknown: dict[str, list[Span]] = {}  # glyph -> its first two places
    count: dict[str, int] = {}
    for r, row in _rows(mp):
        for m in _SPECIAL_GLYPH.finditer(row.glyphs):
            c, g = m.start(), m.group()
            used.add(g)
            if g in region_of:
                cells[region_of[g]].add((c, r))
            elif g not in glyphs and not ctx.broke("legend") and g not in ctx.muted_names:
                count[g] = count.get(g, 0) + 1
                if count[g] <= 2:
                    unknown.setdefault(g, []).append(row.glyph_span(c))
    for g, places in unknown.items():
        notes = []
        if len(places) > 1:
            more = f" (it appears {count[g]:,} times)" if count[g] > 2 else ""
            notes = [Note(f"'{g}' is also used here{more}", places[1])]
        ctx.report(error("E303", f"glyph '{g}' is not in the legend", places[0], notes=notes,
                         suggestion=f"add '{g} = REGION' to the legend, or use '.' "
                                    "for free space and '#' for an obstacle"))
    for g, entry in glyphs.items():
        if g not in used:
            ctx.report(warning("W301", f"legend glyph '{g}' does not appear in the map",
                               entry.glyph.span))


def cell(ctx: Context, grid: Grid | None, ref: sx.CellRef) -> Cell | None:
    """The cell `(c, r)` names, or None (with an error) if it is not a cell of the grid."""
    c = ctx.number(ref.column, "a cell column", integer=True)
    r = ctx.number(ref.row, "a cell row", integer=True)
    if c is None or r is None or grid is None:
        return None
    found = (int(c), int(r))
    if not grid.contains(found):
        ctx.report(error("E304", f"cell {found} is outside the {grid.columns} x "
                                 f"{grid.rows} grid", ref.span,
                         suggestion=f"columns run 0..{grid.columns - 1} and rows "
                                    f"0..{grid.rows - 1}, (0,0) is the lower-left cell"))
        return None
    return found


def all_cells(grid: Grid | None) -> frozenset[Cell]:
    if grid is None:
        return frozenset()
    return frozenset((c, r) for c in range(grid.columns) for r in range(grid.rows))
