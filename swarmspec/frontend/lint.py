"""Lint: warnings and information on a mission that is already valid, and the errors only
a whole mission shows (a goal_tolerance too large for the cells).

A tuple of small pure checks, each taking the syntax tree and the resolved
mission and yielding diagnostics (the shape of sqlglot's optimizer rules).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Iterator, Sequence

from swarmspec import formula as fm
from swarmspec.controller.program import EPS, State
from swarmspec.diagnostics import Diagnostic, Note, error, info, warning
from swarmspec.frontend import syntax as sx
from swarmspec.limits import MAX_START_CELLS, MAX_TRUTH_TABLE_ATOMS
from swarmspec.mission import OBSTACLE, ClauseKind, Mission, Point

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




class Budget:
    """Truth-table rows a check may still evaluate: the pairwise checks (W707, W708) stay
    within a second or two on a hostile file of thousands of clauses or regions."""

    def __init__(self, rows: int = 200_000) -> None:
        self.rows = rows

    def spend(self, rows: int) -> bool:
        self.rows -= rows
        return self.rows >= 0


def _valid(f: fm.Formula, fixed: dict[tuple[bool, str], bool],
           budget: Budget | None = None) -> bool | None:
    """Whether `f` holds under every assignment extending `fixed`; None when there are too
    many atoms to enumerate or the budget is spent."""
    keys = sorted({_key(p, leaf) for p, leaf in _leaves(f)} - set(fixed))
    if len(keys) > MAX_TRUTH_TABLE_ATOMS or (budget is not None
                                              and not budget.spend(2 ** len(keys))):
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


def formations_touching_walls(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    """A formation that fills a cell to its edge has no room for error next to a wall: any
    error in a measured position puts a robot's disc into it."""
    p, half = mission.params, mission.grid.cell_size / 2
    for formation in mission.formations:
        reach = max(max(abs(x), abs(y)) for x, y in formation.offsets) + p.radius
        clearance = half - reach
        if clearance < -EPS or clearance > p.position_noise + EPS:
            continue  # it never stands in a cell with walls round it, or it has the room
        room = max(clearance, 0.0)
        if p.position_noise > 0:
            problem = (f"the controller keeps position_noise {p.position_noise:g} m from every "
                       "wall, so it cannot stand in a cell next to one")
        else:
            problem = ("next to a wall or the workspace's edge, any error in a measured position "
                       "puts a robot into it")
        yield warning("W408", f"formation '{formation.name}' leaves {room:.3g} m between its "
                              f"robots' discs and the edges of a {2 * half:g} m cell: {problem}",
                      formation.span,
                      suggestion="declare the robots' position_noise in the swarm block (the "
                                 "barriers then keep that much room), or draw the offsets in")


EXHAUSTIVE_ROBOTS = 7
"""Up to this many robots W409 tries every assignment (7! = 5040)."""


def _shape_distance(a: Sequence[Point], b: Sequence[Point]) -> tuple[float, tuple[int, ...]]:
    """The least, over assignments sigma of robots to b's slots, of the largest
    |a_ij - b_sigma(i)sigma(j)|: how far apart the monitor's and the controller's arrival
    test sees the two shapes. Exhaustive up to EXHAUSTIVE_ROBOTS robots, else the assignment
    of least squared distance between the centred offsets."""
    r = len(a)
    if r <= EXHAUSTIVE_ROBOTS:
        candidates: Iterable[tuple[int, ...]] = itertools.permutations(range(r))
    else:
        from scipy.optimize import linear_sum_assignment

        ca, cb = _centred(a), _centred(b)
        cost = [[(xa - xb) ** 2 + (ya - yb) ** 2 for xb, yb in cb] for xa, ya in ca]
        candidates = [tuple(int(k) for k in linear_sum_assignment(cost)[1])]
    return min(((_largest_pair_gap(a, b, sigma), sigma) for sigma in candidates),
               key=lambda found: found[0])


def _centred(points: Sequence[Point]) -> list[Point]:
    mx = sum(x for x, _ in points) / len(points)
    my = sum(y for _, y in points) / len(points)
    return [(x - mx, y - my) for x, y in points]


def _largest_pair_gap(a: Sequence[Point], b: Sequence[Point], sigma: Sequence[int]) -> float:
    return max((math.hypot(a[i][0] - a[j][0] - b[sigma[i]][0] + b[sigma[j]][0],
                           a[i][1] - a[j][1] - b[sigma[i]][1] + b[sigma[j]][1])
                for i, j in itertools.combinations(range(len(a)), 2)), default=0.0)


def formations_too_alike(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    """Two formations within 2 x formation_tolerance of each other (under the best
    assignment) share arrivals: a swarm halfway between them is within the tolerance of
    both, so neither the controller nor the monitor can tell which one it is in."""
    tolerance = mission.params.formation_tolerance
    for f, g in itertools.combinations(mission.formations, 2):
        if len(f.offsets) != len(g.offsets) or len(f.offsets) < 2:
            continue
        gap, sigma = _shape_distance(f.offsets, g.offsets)
        if gap > 2.0 * tolerance:
            continue
        slots = ", ".join(f"{i} -> {k}" for i, k in enumerate(sigma))
        yield warning("W409", f"formations '{f.name}' and '{g.name}' are {gap:.3g} m apart "
                              f"under the best assignment of robots to slots ({slots}), not "
                              f"more than 2 x formation_tolerance = {2 * tolerance:g} m: a swarm "
                              "within the tolerance of one can be within it of the other",
                      g.span, notes=[Note(f"'{f.name}' is here", f.span)],
                      suggestion=f"make the two shapes differ by more than {2 * tolerance:g} m, "
                                 f"or set formation_tolerance below {gap / 2:.3g}")


def unused_inputs(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    """Inputs no clause mentions: each still multiplies the game's input space."""
    used = {a.name for clause in (*mission.assumptions, *mission.guarantees)
            for a in fm.atoms(clause.body)}
    for inp in mission.inputs:
        if inp.name not in used:
            size = len(inp.domain) if not inp.is_bool else 2
            yield warning("W706", f"input '{inp.name}' is used in no assumption or guarantee: it "
                                  f"multiplies the game's input space by {size} for nothing",
                          inp.span, suggestion="use it in a formula or remove it")


def _system_key(atom: fm.Atom | fm.Compare) -> bool:
    return isinstance(atom, fm.Atom) and atom.kind in ("region", "formation")


def _state_values(mission: Mission, cell: tuple[int, int], formation: str
                  ) -> dict[tuple[bool, str], bool]:
    """The current-step system atoms at (cell, formation), keyed like `_key`."""
    inside = set(mission.regions_of(cell))
    values = {(False, r.name): r.name in inside for r in mission.regions}
    values.update({(False, f.name): f.name == formation for f in mission.formations})
    return values


def _label_patterns(mission: Mission) -> dict[frozenset[str], tuple[int, int]]:
    """Each distinct set of regions a free cell lies in, with its first such cell (region
    by region, not cell by cell: a 1024 x 1024 map has a million free cells)."""
    grid = mission.grid
    covering: dict[tuple[int, int], set[str]] = {}
    for region in mission.regions:
        if region.name == OBSTACLE:
            continue
        for cell in region.cells:
            if grid.contains(cell) and cell not in grid.obstacles:
                covering.setdefault(cell, set()).add(region.name)
    patterns: dict[frozenset[str], tuple[int, int]] = {}
    for cell in sorted(covering):
        patterns.setdefault(frozenset(covering[cell]), cell)
    cells = ((c, r) for c in range(grid.columns) for r in range(grid.rows))
    bare = next((cell for cell in cells if cell not in covering
                 and cell not in grid.obstacles), None)
    if bare is not None:
        patterns[frozenset()] = bare
    return dict(sorted(patterns.items(), key=lambda item: item[1]))


def _falsified_at(mission: Mission, body: fm.Formula, budget: Budget) -> State | None:
    """A state (free cell, formation) at which no inputs, current or next, make `body`
    true: there the swarm alone breaks it (inputs treated as independent, so this errs
    towards not reporting)."""
    for cell in _label_patterns(mission).values():
        for formation in mission.formation_names:
            if _valid(fm.Not(body, body.span), _state_values(mission, cell, formation),
                      budget):
                return cell, formation
    return None


def assumptions_about_the_swarm(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    """Assumptions that the swarm's own state can make false (the strategy may then 'win'
    by breaking them rather than by meeting the guarantees)."""
    budget = Budget()
    for clause in mission.assumptions:
        if clause.kind is ClauseKind.INIT or not any(
                _system_key(a) for _, a in _leaves(clause.body)):
            continue
        found = _falsified_at(mission, clause.body, budget)
        if found is None:
            continue
        (c, r), formation = found
        how = ("by staying" if clause.kind is ClauseKind.LIVENESS else "by moving") + \
            f" where no inputs satisfy it, e.g. at ({c},{r}) in formation '{formation}'"
        yield warning("W708", "this assumption constrains the swarm, not the environment: the "
                              f"swarm can break it {how}", clause.span,
                      notes=[Note("a controller that breaks an assumption meets the "
                                  "specification vacuously, so synthesis may choose that "
                                  "instead of the guarantees")],
                      suggestion="state assumptions about the inputs only, or as a reaction "
                                 "(always (door -> next open))")


def implied_liveness(tree: sx.File, mission: Mission) -> Iterator[Diagnostic]:
    """Liveness guarantees that an assumption already implies, or that the start meets
    for ever when every liveness guarantee does (the swarm then never needs to move)."""
    live = [c for c in mission.guarantees if c.kind is ClauseKind.LIVENESS]
    implied = set()
    budget = Budget()
    for clause in live:
        for a in mission.assumptions:
            if a.kind is ClauseKind.LIVENESS and _valid(
                    fm.Implies(a.body, clause.body, clause.span), {}, budget):
                yield warning("W707", "this liveness guarantee is already met whenever the "
                                      f"assumption on line {a.span.line} holds: it asks nothing "
                                      "of the swarm", clause.span,
                              notes=[Note("the assumption implying it", a.span)],
                              suggestion="remove it, or say what the swarm must do")
                implied.add(clause.span)
                break
    start = mission.start
    if not live or len(start.cells) > MAX_START_CELLS:
        return
    values = [_state_values(mission, cell, start.formation) for cell in start.cells]
    if all(_valid(c.body, v, budget) for c in live for v in values):
        for clause in (c for c in live if c.span not in implied):
            yield warning("W707", "this liveness guarantee holds at the start whatever the "
                                  "inputs, like every other: the swarm meets the mission by "
                                  "never moving", clause.span,
                          notes=[Note("the start", start.span)],
                          suggestion="add the goal the swarm should visit")


CHECKS: tuple[Check, ...] = (
    unused_regions,
    unused_defines,
    unreachable_regions,
    vacuous_guarantees,
    arrival_outside_the_cell,
    formations_touching_walls,
    formations_too_alike,
    unused_inputs,
    assumptions_about_the_swarm,
    implied_liveness,
)


def run(tree: sx.File, mission: Mission) -> list[Diagnostic]:
    return [d for check in CHECKS for d in check(tree, mission)]
