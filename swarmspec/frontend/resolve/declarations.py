"""The mission's name, the declared names, inputs, formations (with their geometry), `only`
and `start`."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from itertools import combinations

from swarmspec import formula as fm
from swarmspec.controller.params import QpParams
from swarmspec.diagnostics import Note, Span, error, warning
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.context import RESERVED, Context, did_you_mean
from swarmspec.frontend.resolve.grid import cell
from swarmspec.frontend.resolve.params import SWARM_PARAMS, Parameters
from swarmspec.frontend.resolve.regions import Regions
from swarmspec.limits import MAX_FORMATION_EXTENT
from swarmspec.mission import Cell, Formation, Grid, Input, OnlyRule, Start

BOOL_DOMAIN: tuple[bool, bool] = (False, True)


def _g(x: float) -> str:
    """A short number for messages, never '-0'."""
    text = f"{x:.4g}"
    return "0" if text in ("-0", "0") else text


def mission_name(ctx: Context) -> str:
    """The `mission` statement's name, or one made from the file name (with a warning)."""
    stmt = ctx.single(sx.MissionStmt, "mission")
    if stmt is not None:
        return str(stmt.name.text)
    if ctx.broke("mission"):
        return "mission"  # no Mission comes out of a file with a syntax error anyway
    stem = ctx.file.rsplit("/", 1)[-1].removesuffix(".swarm")
    fallback = "".join(ch if ch.isalnum() or ch == "_" else "_" for ch in stem) or "mission"
    if fallback[0].isdigit():
        fallback = "_" + fallback
    ctx.report(warning("W101", f"no 'mission' statement: the mission is named '{fallback}' "
                               "after its file", Span.point(ctx.file, 1, 1),
                       suggestion=f"add 'mission {fallback}' as the first line"))
    return fallback


@dataclass(frozen=True)
class Named:
    """The region and define statements whose names were declared (in file order)."""

    regions: Mapping[str, sx.RegionStmt]
    defines: Mapping[str, sx.DefineStmt]


def declare_names(ctx: Context) -> Named:
    """Declare every region, formation, input and define name, in file order."""
    regions: dict[str, sx.RegionStmt] = {}
    defines: dict[str, sx.DefineStmt] = {}
    for stmt in ctx.tree.statements:
        if isinstance(stmt, sx.RegionStmt) and ctx.declare(stmt.name, "region"):
            regions[stmt.name.text] = stmt
        elif isinstance(stmt, sx.FormationStmt):
            ctx.declare(stmt.name, "formation")
        elif isinstance(stmt, sx.InputStmt):
            ctx.declare(stmt.name, "input")
        elif isinstance(stmt, sx.DefineStmt) and ctx.declare(stmt.name, "define"):
            defines[stmt.name.text] = stmt
    return Named(regions, defines)


# -- inputs ----------------------------------------------------------------------

def inputs(ctx: Context) -> dict[str, Input]:
    """The declared inputs, by name, in file order."""
    found: dict[str, Input] = {}
    for stmt in ctx.statements(sx.InputStmt):
        if not ctx.declared_here(stmt.name):
            continue
        domain = BOOL_DOMAIN if stmt.domain is None else _enum_domain(ctx, stmt)
        initial = _initial_value(ctx, stmt, domain)
        found[stmt.name.text] = Input(stmt.name.text, domain, initial, stmt.span)
    return found


def _enum_domain(ctx: Context, stmt: sx.InputStmt) -> tuple[str, ...]:
    values: dict[str, Span] = {}
    for v in stmt.domain or ():
        if v.text in RESERVED:
            # `mode == next` would not parse: the value could never be compared with.
            hint = ("for a yes/no signal declare 'input NAME : bool'"
                    if v.text in ("true", "false") else f"choose another value, e.g. '{v.text}_'")
            ctx.report(error("E202", f"'{v.text}' is a reserved word and cannot be a value of "
                                     f"input '{stmt.name.text}'", v.span, suggestion=hint))
        if v.text in values:
            ctx.report(error("E201", f"value '{v.text}' is listed twice", v.span,
                             notes=[Note("first listed here", values[v.text])]))
        else:
            values[v.text] = v.span
    if len(values) < 2:
        ctx.report(warning("W201", f"input '{stmt.name.text}' has only one value: it never "
                                   "changes", stmt.span))
    return tuple(values)


def _initial_value(ctx: Context, stmt: sx.InputStmt,
                   domain: tuple[fm.Value, ...]) -> fm.Value | None:
    if stmt.initial is None:
        return None
    text = stmt.initial.text
    if domain == BOOL_DOMAIN:
        if text in ("true", "false"):
            return text == "true"
        ctx.report(error("E212", f"bool input '{stmt.name.text}' cannot start as '{text}'",
                         stmt.initial.span, suggestion="write 'true' or 'false'"))
        return None
    if text not in domain:
        ctx.report(error("E212", f"'{text}' is not a value of input '{stmt.name.text}'",
                         stmt.initial.span,
                         suggestion=did_you_mean(text, map(str, domain)) or
                         f"the values are: {', '.join(map(str, domain))}"))
        return None
    return text


# -- formations ------------------------------------------------------------------

def formations(ctx: Context, parameters: Parameters, grid: Grid | None) -> dict[str, Formation]:
    """The declared formations, by name, in file order; their geometry is checked against the
    swarm block when it says how many robots there are, and against the cell size."""
    found: dict[str, Formation] = {}
    for stmt in ctx.statements(sx.FormationStmt):
        if not ctx.declared_here(stmt.name):
            continue
        offsets = []
        for p in stmt.offsets:
            x, y = ctx.number(p.x, "an offset"), ctx.number(p.y, "an offset")
            if x is not None and y is not None:
                offsets.append((x, y))
        if len(offsets) != len(stmt.offsets):
            continue
        formation = Formation(stmt.name.text, tuple(offsets), stmt.span)
        found[stmt.name.text] = formation
        if parameters.params is not None and parameters.swarm_span is not None \
                and not ctx.broke("swarm", *SWARM_PARAMS):  # a key lost: its default misleads
            _check_formation(ctx, stmt, formation, parameters)
            if grid is not None:
                _check_extent(ctx, stmt, formation, parameters.params.radius, grid.cell_size)
    if not ctx.statements(sx.FormationStmt) and not ctx.broke("formation"):
        ctx.report(error("E101", "the mission declares no formation", Span.point(ctx.file, 1, 1),
                         suggestion="add e.g. 'formation line = (-0.35, 0) (0, 0) (0.35, 0)'"))
    return found


def _check_formation(ctx: Context, stmt: sx.FormationStmt, f: Formation,
                     parameters: Parameters) -> None:
    swarm, swarm_span = parameters.params, parameters.swarm_span
    assert swarm is not None and swarm_span is not None
    if len(f.offsets) != swarm.robots:
        ctx.report(error("E401", f"formation '{f.name}' has {len(f.offsets)} offsets but the "
                                 f"swarm has {swarm.robots} robots", stmt.span,
                         notes=[Note("the number of robots is set here",
                                     parameters.span_of("swarm", "robots") or swarm_span)],
                         suggestion="give one (x, y) offset per robot"))
        return
    _check_separation(ctx, stmt, f, swarm, parameters.span_of("swarm", "separation"),
                      swarm_span)
    _check_centred(ctx, stmt, f)


def _check_extent(ctx: Context, stmt: sx.FormationStmt, f: Formation, radius: float,
                  cell_size: float) -> None:
    """E410 if a robot's disc reaches farther than MAX_FORMATION_EXTENT cells from the centroid
    (along x or y: the abstraction covers the formation's bounding box with cells)."""
    reach = [max(abs(x), abs(y)) + radius for x, y in f.offsets]
    far = max(range(len(reach)), key=reach.__getitem__)
    if reach[far] <= MAX_FORMATION_EXTENT * cell_size:
        return
    ctx.report(error(
        "E410", f"in formation '{f.name}' robot {far} reaches {_g(reach[far])} m from the "
                f"centroid (offset plus radius), more than {MAX_FORMATION_EXTENT} cells of "
                f"{_g(cell_size)} m", stmt.offsets[far].span,
        suggestion="offsets are in metres, relative to the centroid: use larger cells or a "
                   "tighter formation"))


def _check_separation(ctx: Context, stmt: sx.FormationStmt, f: Formation, swarm: QpParams,
                      separation_span: Span | None, swarm_span: Span) -> None:
    """E402 for the closest pair of robots nearer than `separation`."""
    close = [(math.dist(a, b), i, j) for (i, a), (j, b) in combinations(enumerate(f.offsets), 2)
             if math.dist(a, b) < swarm.separation - 1e-12]
    if not close:
        return
    gap, i, j = min(close)
    others = len(close) - 1
    notes = [Note(f"separation is set here ({swarm.separation:g} m)", separation_span)
             if separation_span else
             Note(f"the default separation is {swarm.separation:g} m; set 'separation' in "
                  "the swarm block", swarm_span)]
    if others:
        notes.append(Note(f"{others} more pair{'s are' if others > 1 else ' is'} "
                          "too close as well"))
    ctx.report(error(
        "E402", f"in formation '{f.name}' robots {i} and {j} are {gap:.3g} m "
                f"apart, closer than the separation {swarm.separation:g} m",
        replace(stmt.offsets[i].span, end_line=stmt.offsets[j].span.end_line,
                end_column=stmt.offsets[j].span.end_column),
        notes=notes, suggestion="spread the offsets, or lower 'separation' in the swarm block"))


def _check_centred(ctx: Context, stmt: sx.FormationStmt, f: Formation) -> None:
    """W402 if the offsets' mean is not the origin: the controller steers the mean."""
    cx = sum(x for x, _ in f.offsets) / len(f.offsets)
    cy = sum(y for _, y in f.offsets) / len(f.offsets)
    if math.hypot(cx, cy) > 1e-9:
        ctx.report(warning(
            "W402", f"the offsets of formation '{f.name}' are not centred: their mean is "
                    f"({_g(cx)}, {_g(cy)})",
            stmt.span,
            notes=[Note("the controller steers the mean of the robots to the waypoint, so "
                        f"every robot sits ({_g(-cx)}, {_g(-cy)}) m away from where these "
                        "offsets place it")],
            suggestion="subtract the mean from every offset"))


# -- only and start --------------------------------------------------------------

def only_rules(ctx: Context, formations: Mapping[str, Formation],
               regions: Regions) -> tuple[OnlyRule, ...]:
    rules = []
    for stmt in ctx.statements(sx.OnlyStmt):
        ok = True
        for f in stmt.formations:
            if f.text not in formations:
                ctx.unknown(f, "formation", formations)
                ok = False
        if stmt.region.text not in regions:
            ctx.unknown(stmt.region, "region", regions.names())
            ok = False
        if ok:
            rules.append(OnlyRule(tuple(f.text for f in stmt.formations), stmt.region.text,
                                  stmt.span))
    return tuple(rules)


def start(ctx: Context, grid: Grid | None, regions: Regions, formations: Mapping[str, Formation],
          only: tuple[OnlyRule, ...]) -> Start | None:
    """The start: free cells, a formation, and no `only` rule forbidding it there."""
    stmt = ctx.single(sx.StartStmt, "start")
    if stmt is None:
        if ctx.broke("start"):
            return None
        ctx.report(error("E101", "the mission has no 'start' statement",
                         Span.point(ctx.file, 1, 1),
                         suggestion="add e.g. 'start home vertical' or 'start (0,0) line'"))
        return None
    cells = _start_cells(ctx, grid, regions, stmt.where)
    if cells is None:
        return None
    formation = stmt.formation.text
    if formation not in formations:
        ctx.unknown(stmt.formation, "formation", formations)
        return None
    for rule in only:
        inside = [c for c in cells if c in regions.cells(rule.region)]
        if inside and formation not in rule.formations:
            ctx.report(error(
                "E505", f"the swarm starts in '{rule.region}' in formation '{formation}', "
                        f"which is not allowed there", stmt.formation.span,
                notes=[Note(f"only {', '.join(rule.formations)} may be used in "
                            f"'{rule.region}'", rule.span)]))
    return Start(tuple(cells), formation, stmt.span)


def _start_cells(ctx: Context, grid: Grid | None, regions: Regions,
                 where: sx.Name | sx.CellRef) -> list[Cell] | None:
    """The cells the swarm may start in, or None (with an error) if there are none."""
    if isinstance(where, sx.CellRef):
        found = cell(ctx, grid, where)
        if found is None:
            return None
        cells = [found]
    else:
        if where.text not in regions:
            ctx.unknown(where, "region", regions.names())
            return None
        cells = sorted(regions.cells(where.text))
        if not cells:
            if grid is not None:  # else the workspace error already explains it
                ctx.report(error("E503", f"start region '{where.text}' has no cells",
                                 where.span))
            return None
    if grid is None:
        return cells
    free = [c for c in cells if c not in grid.obstacles]
    if not free:
        what = (f"start cell {cells[0]} is an obstacle" if isinstance(where, sx.CellRef) else
                f"every cell of start region '{where.text}' is an obstacle")
        ctx.report(error("E501", what, where.span, suggestion="start on a free cell"))
        return None
    # A region is true only in its free cells (docs/language.md), so the swarm starts there.
    return free
