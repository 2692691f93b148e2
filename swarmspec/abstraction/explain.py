"""Why a state or a move is missing from the abstraction, in the user's terms.

The DFTS (`dfts.py`) decides with stencils over every cell at once; this module
re-derives one decision for one state or move and says which robot, which
obstacle cell, which wall or which `only` rule is responsible.
"""

from __future__ import annotations

from swarmspec.abstraction import geometry as geo
from swarmspec.controller.program import EPS, State
from swarmspec.mission import Cell, Mission


def _fmt(p: geo.Point) -> str:
    return f"({p[0]:.2f}, {p[1]:.2f})"


def _blocked_reason(mission: Mission, a: geo.Point, b: geo.Point) -> str | None:
    """Why the capsule a-b (absolute coordinates) is not in free space, or None."""
    grid = mission.grid
    size, radius = grid.cell_size, mission.params.radius
    lo = (min(a[0], b[0]) - radius, min(a[1], b[1]) - radius)
    hi = (max(a[0], b[0]) + radius, max(a[1], b[1]) + radius)
    if lo[0] < -EPS or lo[1] < -EPS or hi[0] > grid.width + EPS or hi[1] > grid.height + EPS:
        return "leaves the workspace"
    for c in range(int(lo[0] // size) - 1, int(hi[0] // size) + 2):
        for r in range(int(lo[1] // size) - 1, int(hi[1] // size) + 2):
            if (c, r) in grid.obstacles:
                box_lo, box_hi = (c * size, r * size), ((c + 1) * size, (r + 1) * size)
                if geo.capsule_overlaps_box(a, b, radius, box_lo, box_hi):
                    return f"overlaps obstacle cell ({c},{r})"
    return None


def _box_reason(mission: Mission, paths: list[tuple[geo.Point, geo.Point]]) -> str | None:
    """Why the bounding box of all robots along `paths` is not obstacle-free, or None."""
    grid = mission.grid
    lo, hi = geo.paths_box(paths, mission.params.radius)
    blocked = grid.blocked_cells((*lo, *hi))
    if not blocked:
        return None
    c, r = blocked[0]
    return (f"the robots' bounding box {_fmt(lo)}-{_fmt(hi)} overlaps "
            f"{'obstacle' if grid.contains((c, r)) else 'outside'} cell ({c},{r}), "
            "and the controller keeps the swarm inside one obstacle-free box")


def why_missing(mission: Mission, cell: Cell, formation: str) -> str | None:
    """Why the abstract state (cell, formation) is not in the DFTS; None if it is."""
    grid = mission.grid
    if formation not in mission.formation_names:
        return f"there is no formation '{formation}'"
    if not grid.contains(cell):
        return f"cell ({cell[0]},{cell[1]}) is outside the {grid.columns} x {grid.rows} workspace"
    if cell in grid.obstacles:
        return f"cell ({cell[0]},{cell[1]}) is an obstacle"
    for rule in mission.only:
        if cell in mission.region(rule.region).cells and formation not in rule.formations:
            line = rule.span.line
            return (f"line {line}: only {', '.join(rule.formations)} may be used in "
                    f"'{rule.region}', which contains ({cell[0]},{cell[1]})")
    cx, cy = grid.center(cell)
    paths = geo.state_paths([(cx + ox, cy + oy)
                             for ox, oy in mission.formation(formation).offsets])
    for i, (p, _) in enumerate(paths):
        reason = _blocked_reason(mission, p, p)
        if reason:
            return f"robot {i}'s disc at {_fmt(p)} {reason}"
    return _box_reason(mission, paths)


def why_missing_edge(mission: Mission, src: State, dst: State) -> str | None:
    """Why there is no DFTS edge src -> dst; None if there is one."""
    for state in (src, dst):
        reason = why_missing(mission, *state)
        if reason:
            return f"state ({state[0][0]},{state[0][1]}) {state[1]} does not exist: {reason}"
    (c0, r0), f0 = src
    (c1, r1), f1 = dst
    grid = mission.grid
    if f0 == f1:
        if (c0, r0) == (c1, r1):
            return None
        if abs(c0 - c1) + abs(r0 - r1) != 1:
            return "moves go to one of the 4 neighbouring cells only"
        a, b = grid.center((c0, r0)), grid.center((c1, r1))
        paths = [((a[0] + ox, a[1] + oy), (b[0] + ox, b[1] + oy))
                 for ox, oy in mission.formation(f0).offsets]
        return _paths_reason(mission, paths)
    if (c0, r0) != (c1, r1):
        return "a formation switch happens in place: moving and switching is two steps"
    cx, cy = grid.center((c0, r0))
    old, new = mission.formation(f0).offsets, mission.formation(f1).offsets
    paths = [((cx + ox, cy + oy), (cx + nx_, cy + ny))
             for (ox, oy), (nx_, ny) in zip(old, new, strict=True)]
    return _paths_reason(mission, paths)


def _paths_reason(mission: Mission, paths: list[tuple[geo.Point, geo.Point]]) -> str | None:
    """Why robots moving along `paths` leave free space, or None."""
    for i, (p, q) in enumerate(paths):
        reason = _blocked_reason(mission, p, q)
        if reason:
            return f"robot {i}'s path from {_fmt(p)} to {_fmt(q)} {reason}"
    return _box_reason(mission, paths)
