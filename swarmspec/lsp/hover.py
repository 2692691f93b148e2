"""Hover: what a name, a parameter, a cell or a clause stands for, from the resolved mission.

A region shows its cells and size, a formation its offsets and the cells it fits in (from
the abstraction's geometry, as the transition system has it), an input its domain and
initial value, a define its formula, a `swarm` / `control` key what `QpParams` says of it
(meaning, unit, default, range), a map glyph or `(c,r)` its cell, and `assume` /
`guarantee` the GR(1) class the clause was put in. When the text has errors there is no
mission: the last mission without errors answers, and the hover says so.

Its work is bounded: cells are counted on the abstraction's arrays, a region is looked at
cell by cell only up to `MAX_HOVER_CELLS`, and the server answers hovers on a worker
thread, so that no hover holds up other requests (a formation hover on a 1000 x 1000 map
held every request for 2.5 to 6.5 s).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import fields

import numpy as np
from lsprotocol import types

from swarmspec.abstraction.dfts import Dfts
from swarmspec.controller.params import Param, QpParams, param_specs
from swarmspec.diagnostics import Span
from swarmspec.frontend import syntax as sx
from swarmspec.limits import MAX_HOVER_CELLS
from swarmspec.lsp.analysis import Analysis
from swarmspec.lsp.convert import Positions
from swarmspec.lsp.index import CellMark, Occurrence
from swarmspec.mission import OBSTACLE, Cell, Formation, Input, Mission

SHOWN_CELLS = 12
"""Cells listed by name before the rest are counted."""

DftsOf = Callable[[Mission], Dfts]


def hover(analysis: Analysis, stale: Mission | None, dfts_of: DftsOf, line: int, column: int,
          at: Positions) -> types.Hover | None:
    """The hover at a 1-based position; `stale` is the last mission without errors."""
    if analysis.index is None:
        return None
    mission, note = analysis.mission, ""
    if mission is None and stale is not None:
        mission, note = stale, "\n\n*(from the last version of the file without errors)*"
    occurrence = analysis.index.at(line, column)
    text: str | None
    if occurrence is not None:
        span = occurrence.span
        text = _about(occurrence, analysis, mission, dfts_of)
    elif (mark := analysis.index.cell_at(line, column)) is not None:
        span, text = mark.span, _cell(mark, mission)
    else:
        found = _clause_at(analysis, line, column)
        if found is None:
            return None
        span, text = found
    if text is None:
        return None
    return types.Hover(types.MarkupContent(types.MarkupKind.Markdown, text + note),
                       at.range(span))


def _about(o: Occurrence, analysis: Analysis, mission: Mission | None,
           dfts_of: DftsOf) -> str | None:
    if o.kind == "param":
        return _param(o.name, mission)
    if o.kind == "value":
        return f"value `{o.name}` of the input `{o.owner}`"
    if o.kind == "define":
        return _define(o.name, analysis)
    if o.kind == "unknown":
        return f"`{o.name}`: not declared"
    if mission is None:
        return f"{o.kind} `{o.name}`"
    if o.kind == "region":
        return _region(o.name, mission)
    if o.kind == "formation" and o.name in mission.formation_names:
        return _formation(mission.formation(o.name), mission, dfts_of(mission))
    if o.kind == "input" and o.name in {i.name for i in mission.inputs}:
        return _input(mission.input(o.name))
    return f"{o.kind} `{o.name}`"


def cells_text(cells: Sequence[Cell], total: int | None = None) -> str:
    """The first cells by name, and how many more of `total` (all of `cells` by default)."""
    shown = " ".join(f"({c},{r})" for c, r in cells[:SHOWN_CELLS])
    more = (len(cells) if total is None else total) - SHOWN_CELLS
    return shown + (f" and {more} more" if more > 0 else "")


def _plural(n: int, word: str) -> str:
    return f"{n} {word}{'' if n == 1 else 's'}"


def _g(x: float) -> str:
    text = f"{x:.4g}"
    return "0" if text in ("-0", "0") else text


def _region(name: str, mission: Mission) -> str:
    region = next((r for r in mission.regions if r.name == name), None)
    if region is None:
        return f"region `{name}`"
    side = mission.grid.cell_size
    size = len(region.cells)
    head = f"region `{name}`: {_plural(size, 'cell')}, {_g(size * side * side)} m²"
    if name == OBSTACLE:
        head += " (the built-in region of every `#` cell: the swarm never enters it)"
    if size > MAX_HOVER_CELLS:
        return head + (f"\n\n(its cells are not listed: a hover looks at regions of up to "
                       f"{MAX_HOVER_CELLS:,} cells)")
    cells = sorted(region.cells, key=lambda c: (c[1], c[0]))
    if name != OBSTACLE and cells:
        blocked = sum(c in mission.grid.obstacles for c in cells)
        cols = [c for c, _ in cells]
        rows = [r for _, r in cells]
        head += (f", within ({min(cols)},{min(rows)}) .. ({max(cols)},{max(rows)})"
                 + (f"; {blocked} on obstacles" if blocked else ""))
    return head + ("\n\n" + cells_text(cells) if cells else "")


def _formation(f: Formation, mission: Mission, dfts: Dfts) -> str:
    offsets = " ".join(f"({_g(x)}, {_g(y)})" for x, y in f.offsets)
    xs, ys = [x for x, _ in f.offsets], [y for _, y in f.offsets]
    closest = min((math.dist(a, b) for k, a in enumerate(f.offsets) for b in f.offsets[k + 1:]),
                  default=math.inf)
    k = dfts.formations.index(f.name)
    grid = mission.grid
    free = grid.columns * grid.rows - sum(map(grid.contains, grid.obstacles))
    # counted and listed on the arrays: a list of a million cells took seconds
    fitting = int(dfts.exists[k].sum())
    rows, cols = np.nonzero(dfts.exists[k].T)  # row by row, as cells are listed
    first = [(int(c), int(r)) for c, r in zip(cols[:SHOWN_CELLS], rows[:SHOWN_CELLS],
                                                strict=True)]
    forbidden = int((~dfts.allowed[k]).sum()) if free else 0
    lines = [
        f"formation `{f.name}`: {_plural(len(f.offsets), 'robot')}, offsets from the centroid "
        f"(m): {offsets}",
        f"extent {_g(max(xs) - min(xs))} x {_g(max(ys) - min(ys))} m between robot centres; "
        + (f"closest pair {_g(closest)} m (separation {_g(mission.params.separation)} m)"
           if closest < math.inf else "a single robot"),
        f"fits in {fitting} of {free} free cells"
        + (f": {cells_text(first, fitting)}" if fitting else "")
        + (f" ({forbidden} cells are closed to it by `only` rules)" if forbidden else ""),
    ]
    return "\n\n".join(lines)


def _input(i: Input) -> str:
    if i.is_bool:
        kind = "bool"
    else:
        kind = "one of {" + ", ".join(map(str, i.domain)) + "}"
    if i.initial is None:
        start = "no initial value: the controller must handle every one"
    else:
        start = f"initially `{str(i.initial).lower() if i.is_bool else i.initial}`"
    return f"input `{i.name}`: {kind}, set by the environment at every step; {start}"


def _define(name: str, analysis: Analysis) -> str:
    assert analysis.tree is not None
    stmt = next((s for s in analysis.tree.statements
                 if isinstance(s, sx.DefineStmt) and s.name.text == name), None)
    if stmt is None:
        return f"define `{name}`"
    span = stmt.formula.span
    body = analysis.source.line(span.line) or ""
    text = body[span.column - 1:span.end_column - 1] if span.end_line == span.line else body
    return f"define `{name}` = `{text}`"


def _param(key: str, mission: Mission | None) -> str | None:
    spec: Param | None = param_specs().get(key)
    if spec is None or spec.block is None:
        return None
    default = next((f.default for f in fields(QpParams) if f.name == key), None)
    unit = f" [{spec.unit}]" if spec.unit else ""
    lines = [f"`{key}` ({spec.block}){unit}: {spec.meaning}",
             f"valid: {spec.range_text()}"
             + ("" if default is None or not isinstance(default, (int, float, str))
                else f"; default {default}")]
    if mission is not None:
        lines.append(f"this mission: {getattr(mission.params, key)}")
    return "\n\n".join(lines)


def _cell(mark: CellMark, mission: Mission | None) -> str:
    c, r = mark.cell
    head = f"cell ({c},{r})" + (f", glyph `{mark.glyph}`" if mark.glyph else "")
    if mission is None:
        return head
    grid = mission.grid
    if not grid.contains(mark.cell):
        return head + f": outside the {grid.columns} x {grid.rows} grid"
    x, y = grid.center(mark.cell)
    regions = [n for n in mission.regions_of(mark.cell) if n != OBSTACLE]
    what = "an obstacle" if mark.cell in grid.obstacles else "free"
    return (head + f": {what}, centre ({_g(x)}, {_g(y)}) m"
            + (f"; in {', '.join(f'`{n}`' for n in regions)}" if regions else ""))


def _clause_at(analysis: Analysis, line: int, column: int) -> tuple[Span, str] | None:
    """The GR(1) class of the clause whose `assume` / `guarantee` keyword is under the cursor."""
    mission = analysis.mission
    if mission is None:
        return None
    for role, clauses in (("assume", mission.assumptions), ("guarantee", mission.guarantees)):
        for clause in clauses:
            s = clause.span
            if s.line == line and s.column <= column <= s.column + len(role):
                keyword = Span(s.file, s.line, s.column, s.line, s.column + len(role))
                return keyword, f"{role} ({clause.kind.value}): `{' '.join(clause.text.split())}`"
    return None
