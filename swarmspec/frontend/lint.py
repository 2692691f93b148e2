"""Lint: warnings and information on a mission that is already valid, and the errors only
a whole mission shows (a goal_tolerance too large for the cells).

A tuple of small pure checks, each taking the syntax tree and the resolved
mission and yielding diagnostics (the shape of sqlglot's optimizer rules).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator

from swarmspec import formula as fm
from swarmspec.diagnostics import Diagnostic, Note, error, info, warning
from swarmspec.frontend import syntax as sx
from swarmspec.limits import MAX_TRUTH_TABLE_ATOMS
from swarmspec.mission import OBSTACLE, ClauseKind, Mission

Check = Callable[[sx.File, Mission], Iterator[Diagnostic]]


def _referenced_names(tree: sx.File) -> set[str]:
    """Every name used anywhere except where it is declared."""
    names: set[str] = set()
    for stmt in tree.statements:
        if isinstance(stmt, (sx.ClauseStmt, sx.DefineStmt)):
            names.update(a.name for a in fm.atoms(stmt.formula))
        elif isinstance(stmt, sx.OnlyStmt):
            names.add(stmt.region.text)
            names.update(f.text for f in stmt.formations)
        elif isinstance(stmt, sx.StartStmt):
            names.add(stmt.formation.text)
            if isinstance(stmt.where, sx.Name):
                names.add(stmt.where.text)
        elif isinstance(stmt, sx.RegionStmt):
            names.update(_region_refs(stmt.expr))
    return names


def _region_refs(expr: sx.RegionExpr) -> Iterator[str]:
    stack = [expr]
    while stack:
        e = stack.pop()
        if isinstance(e, sx.RegionRef):
            yield e.name.text
        elif isinstance(e, (sx.RegionUnion, sx.RegionInter)):
            stack += [e.left, e.right]
        elif isinstance(e, sx.RegionComplement):
            stack.append(e.operand)


def unused_regions(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    used = _referenced_names(tree)
    for region in mission.regions:
        if region.name != OBSTACLE and region.name not in used:
            yield warning("W701", f"region '{region.name}' is declared but never used",
                          region.span, suggestion="use it in a formula or remove it")


def unused_defines(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    used = _referenced_names(tree)
    for stmt in tree.statements:
        if isinstance(stmt, sx.DefineStmt) and stmt.name.text not in used:
            yield warning("W704", f"define '{stmt.name.text}' is never used", stmt.name.span)


def unreachable_regions(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    obstacles = mission.grid.obstacles
    # A legend region is empty only when its glyph is missing from the map: W301 says so.
    from_legend = {e.region.text for s in tree.statements if isinstance(s, sx.LegendStmt)
                   for e in s.entries}
    for region in mission.regions:
        if region.name == OBSTACLE:
            continue
        if not region.cells:
            if region.name not in from_legend:
                yield warning("W705", f"region '{region.name}' has no cells: it is never true",
                              region.span)
        elif region.cells <= obstacles:
            yield warning("W703", f"region '{region.name}' lies entirely on obstacles: the swarm "
                                  "can never be there", region.span)


def _leaves(f: fm.Formula) -> Iterator[tuple[bool, fm.Atom | fm.Compare]]:
    """Atoms of a safety body, each with whether it sits under `next`."""
    stack: list[tuple[fm.Formula, bool]] = [(f, False)]
    while stack:
        node, primed = stack.pop()
        if isinstance(node, (fm.Atom, fm.Compare)):
            yield primed, node
        stack.extend((child, primed or isinstance(node, fm.Next)) for child in fm.children(node))


def _key(primed: bool, leaf: fm.Atom | fm.Compare) -> tuple[bool, str]:
    if isinstance(leaf, fm.Compare):
        return primed, f"{leaf.name}=={leaf.value}"
    return primed, leaf.name


def _lookup(env: dict[tuple[bool, str], bool]) -> Callable[[fm.Atom | fm.Compare, bool], bool]:
    """Atom values from a truth assignment keyed like `_key`."""
    def leaf(atom: fm.Atom | fm.Compare, primed: bool) -> bool:
        value = env[_key(primed, atom)]
        return not value if isinstance(atom, fm.Compare) and atom.op == "!=" else value

    return leaf


def _valid(f: fm.Formula, fixed: dict[tuple[bool, str], bool]) -> bool | None:
    keys = sorted({_key(p, leaf) for p, leaf in _leaves(f)} - set(fixed))
    if len(keys) > MAX_TRUTH_TABLE_ATOMS:
        return None
    for values in itertools.product((False, True), repeat=len(keys)):
        if not fm.evaluate(f, _lookup({**fixed, **dict(zip(keys, values, strict=True))})):
            return False
    return True


def vacuous_guarantees(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    never_there = {(p, OBSTACLE): False for p in (False, True)}
    for clause in mission.guarantees:
        if clause.kind is not ClauseKind.SAFETY:
            continue
        if _valid(clause.body, {}):
            yield info("I702", "this guarantee is always true: it constrains nothing",
                       clause.span)
        elif _valid(clause.body, never_there):
            yield info("I701", "this guarantee holds by construction: the swarm never enters an "
                               "obstacle cell (the transition system has no states there)",
                       clause.span,
                       notes=[Note("it is kept, and checked by the monitor, but costs nothing")])


def arrival_outside_the_cell(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    """The controller calls a cell reached when the centroid is within goal_tolerance of its
    centre; from half a cell on, that can be in the next cell."""
    cell, tolerance = mission.grid.cell_size, mission.params.goal_tolerance
    if tolerance < cell / 2:
        return
    span = mission.param_span("goal_tolerance") or next(
        s.span for s in tree.statements if isinstance(s, sx.WorkspaceStmt))
    yield error("E407", f"goal_tolerance {tolerance:g} m lets the swarm 'reach' a cell with "
                        f"its centroid outside it: the cells are {cell:g} m wide, so it must "
                        f"be below {cell / 2:g} m (half a cell)", span,
                notes=[Note("the controller ends an abstract step when the centroid is within "
                            "goal_tolerance of the cell's centre; region and formation atoms "
                            "are about where the swarm really is")],
                suggestion=f"set goal_tolerance below {cell / 2:g}"
                           + (" (or leave it out: the default 0.15 m fits)" if cell > 0.3 else
                              f", e.g. {cell / 4:g}"))


CHECKS: tuple[Check, ...] = (
    unused_regions,
    unused_defines,
    unreachable_regions,
    vacuous_guarantees,
    arrival_outside_the_cell,
)


def run(tree: sx.File, mission: Mission) -> list[Diagnostic]:
    return [d for check in CHECKS for d in check(tree, mission)]
