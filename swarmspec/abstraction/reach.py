"""Why no state of a goal can be reached from the start: walls, `only` rules, pruned moves, or
a formation that does not fit.

The abstraction is taken apart one layer at a time: the DFTS synthesis solved (the QP stage's
pruning applied), the geometric DFTS (before pruning), and the DFTS the map would give
without the `only` rules. The first layer in which a goal state is reachable from the start
names the cause; `reach.diagnose` then says which cells, rules or moves are involved.
Reachability here ignores the inputs and the safety guarantees (the game handles those).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, replace
from itertools import product

import numpy as np

from swarmspec import formula as fm
from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction.dfts import DIRECTIONS, Dfts, region_table
from swarmspec.abstraction.explain import why_missing
from swarmspec.controller.program import Edge, StateKey
from swarmspec.limits import MAX_GOAL_VALUATIONS
from swarmspec.mission import Cell, Clause, Mission, OnlyRule

SHOWN = 6
"""Cells listed in a message before '...'."""


@dataclass(frozen=True)
class Unreachable:
    """No state where `goal` can hold is reachable from the start."""

    cause: str
    """"walls", "only", "pruned" or "formation"."""
    goal: Clause
    message: str
    cells: tuple[Cell, ...] = ()
    formations: tuple[str, ...] = ()
    rules: tuple[OnlyRule, ...] = ()
    pruned: tuple[Edge, ...] = ()
    """For "pruned": the dropped moves from states the start reaches toward the goal."""


def cells_text(cells: Iterable[Cell]) -> str:
    cells = sorted(cells)
    text = ", ".join(f"({c},{r})" for c, r in cells[:SHOWN])
    return text + (f" and {len(cells) - SHOWN} more" if len(cells) > SHOWN else "")


def goal_table(mission: Mission, body: fm.Formula) -> np.ndarray:
    """`table[f, c, r]`: the state formula `body` holds at ((c, r), f) for some inputs."""
    grid = mission.grid
    shape = (len(mission.formations), grid.columns, grid.rows)
    names = sorted({a.name for a in fm.atoms(body) if isinstance(a, fm.Compare)
                    or a.kind == "input"})
    domains = [mission.input(n).domain for n in names]
    if np.prod([len(d) for d in domains]) > MAX_GOAL_VALUATIONS:
        return np.ones(shape, dtype=bool)  # too many to list: every state may satisfy it
    out = np.zeros(shape, dtype=bool)
    algebra: fm.Algebra[np.ndarray] = fm.bitwise(lambda v: np.full(shape, v), np.equal)
    for values in product(*domains):
        env: dict[str, object] = dict(zip(names, values, strict=True))

        def leaf(a: fm.Atom | fm.Compare, primed: bool, env: dict[str, object] = env
                 ) -> np.ndarray:
            if isinstance(a, fm.Compare):
                return np.full(shape, (env[a.name] == a.value) == (a.op == "=="))
            if a.kind == "input":
                return np.full(shape, bool(env[a.name]))
            if a.kind == "formation":
                table = np.zeros(shape, dtype=bool)
                table[mission.formation_names.index(a.name)] = True
                return table
            return np.broadcast_to(region_table(mission, a.name), shape).copy()

        out |= np.asarray(fm.fold(body, leaf, algebra))
    return out


SPARSE_SEARCH_STATES = 50_000
"""From this many states up, `reachable` runs scipy's breadth-first search over a sparse
matrix; below it, a plain one (importing scipy.sparse costs more than searching there)."""


def reachable(d: Dfts, starts: Iterable[StateKey]) -> np.ndarray:
    """`seen[f, c, r]`: the state is reachable from `starts` along the DFTS's edges (one
    breadth-first search over the edge list, from a source joined to the starts: a sweep
    per cell of distance costs seconds on a 1024 x 1024 map)."""
    shape = d.exists.shape
    size = int(np.prod(shape))
    seeds = sorted({int(np.ravel_multi_index((f, c, r), shape)) for f, c, r in starts
                    if d.exists[f, c, r]})
    src, dst = _edges(d, np.arange(size).reshape(shape), size, seeds)
    search = _sparse_search if size >= SPARSE_SEARCH_STATES else _plain_search
    return search(size + 1, src, dst, size)[:size].reshape(shape)


def _edges(d: Dfts, index: np.ndarray, source: int, seeds: list[int]
           ) -> tuple[np.ndarray, np.ndarray]:
    """Every edge of the DFTS as (source, target) flat state indices, and one from
    `source` to each seed (concatenated once: on a 1024 x 1024 map they are 17 million)."""
    src, dst = [np.full(len(seeds), source, dtype=np.int64)], [np.asarray(seeds, np.int64)]
    for kind, f, k, cells in d.edge_kinds():
        cs, rs = np.nonzero(cells)
        g, dx, dy = d.edge_target(kind, f, k)
        src.append(index[f, cs, rs])
        dst.append(index[g, cs + dx, rs + dy])
    return np.concatenate(src), np.concatenate(dst)


def _plain_search(nodes: int, src: np.ndarray, dst: np.ndarray, source: int) -> np.ndarray:
    order = np.argsort(src, kind="stable")
    targets = dst[order].tolist()
    bounds = np.searchsorted(src[order], np.arange(nodes + 1)).tolist()
    seen = [False] * nodes
    seen[source] = True
    queue = deque([source])
    while queue:
        s = queue.popleft()
        for t in targets[bounds[s]:bounds[s + 1]]:
            if not seen[t]:
                seen[t] = True
                queue.append(t)
    return np.array(seen, dtype=bool)


def _sparse_search(nodes: int, src: np.ndarray, dst: np.ndarray, source: int) -> np.ndarray:
    """The same search in scipy (C)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import breadth_first_order

    graph = coo_matrix((np.ones(len(src), dtype=np.int8), (src, dst)),
                       shape=(nodes, nodes)).tocsr()
    order = breadth_first_order(graph, source, directed=True, return_predecessors=False)
    seen = np.zeros(nodes, dtype=bool)
    seen[order] = True
    return seen


def start_keys(mission: Mission) -> list[StateKey]:
    f0 = mission.formation_names.index(mission.start.formation)
    return [(f0, c, r) for c, r in sorted(mission.start.cells)]


def without_only(mission: Mission, rules: Sequence[OnlyRule] = ()) -> Dfts:
    """The geometric DFTS with only `rules` of the mission's `only` rules kept."""
    return dfts_mod.build(replace(mission, only=tuple(rules)))


def diagnose(mission: Mission, geometric: Dfts, pruned: Dfts, pruned_edges: Sequence[Edge],
             goal: Clause) -> Unreachable | None:
    """Why no state of the liveness guarantee `goal` is reachable, or None if one is."""
    starts = start_keys(mission)
    target = goal_table(mission, goal.body)
    reach_p = reachable(pruned, starts)
    if (target & reach_p).any():
        return None
    reach_g = reachable(geometric, starts)
    if (target & reach_g).any():
        return _pruned(mission, goal, reach_p, pruned_edges)
    free = without_only(mission) if mission.only else geometric
    if not (target & geometric.exists).any():
        if (target & free.exists).any():
            return _only_forbids(mission, goal, target & free.exists)
        return _does_not_fit(mission, goal, target)
    if mission.only and (target & reachable(free, starts)).any():
        return _only_closes(mission, goal, target, starts)
    return _walls(mission, goal, target & geometric.exists, reach_g)


def _pruned(mission: Mission, goal: Clause, reach: np.ndarray, edges: Sequence[Edge]
            ) -> Unreachable:
    names = mission.formation_names
    frontier = tuple(e for e in edges if reach[names.index(e[0][1]), *e[0][0]]
                     and not reach[names.index(e[1][1]), *e[1][0]])
    return Unreachable(
        "pruned", goal,
        f"the map lets the swarm reach '{goal.text}', but the QP stage dropped the moves on "
        f"the way: {len(frontier)} move(s) out of the states the start still reaches, "
        f"e.g. {_edge_text(frontier[0]) if frontier else 'none'}",
        tuple(sorted({e[0][0] for e in frontier})), tuple(sorted({e[1][1] for e in frontier})),
        pruned=frontier)


def _edge_text(edge: Edge) -> str:
    (a, f), (b, g) = edge
    return f"({a[0]},{a[1]}) {f} -> ({b[0]},{b[1]}) {g}"


def _forbidding(mission: Mission, states: np.ndarray) -> tuple[OnlyRule, ...]:
    """The `only` rules that forbid some of `states` (f, c, r)."""
    names = mission.formation_names
    out = []
    for rule in mission.only:
        cells = mission.region(rule.region).cells
        if any((c, r) in cells and names[f] not in rule.formations
               for f, c, r in zip(*np.nonzero(states), strict=True)):
            out.append(rule)
    return tuple(out)


def rule_text(rule: OnlyRule) -> str:
    return f"line {rule.span.line}: 'only {', '.join(rule.formations)} in {rule.region}'"


def _only_forbids(mission: Mission, goal: Clause, states: np.ndarray) -> Unreachable:
    rules = _forbidding(mission, states)
    cells = tuple(sorted({(int(c), int(r)) for _, c, r in zip(*np.nonzero(states),
                                                              strict=True)}))
    forms = tuple(sorted({mission.formation_names[f] for f in np.nonzero(states)[0]}))
    return Unreachable(
        "only", goal,
        f"'{goal.text}' needs {', '.join(forms)} at {cells_text(cells)}, which "
        f"{'; '.join(rule_text(r) for r in rules)} forbids", cells, forms, rules)


def _does_not_fit(mission: Mission, goal: Clause, target: np.ndarray) -> Unreachable:
    names = mission.formation_names
    free = [(int(f), int(c), int(r)) for f, c, r in zip(*np.nonzero(target), strict=True)
            if (c, r) not in mission.grid.obstacles]
    if not free:
        cells = tuple(sorted({(int(c), int(r)) for _, c, r in zip(*np.nonzero(target),
                                                                  strict=True)}))
        return Unreachable("walls", goal, f"'{goal.text}' holds only on obstacle cells "
                                          f"({cells_text(cells)})", cells)
    f, c, r = free[0]
    forms = tuple(sorted({names[k] for k, _, _ in free}))
    cells = tuple(sorted({(c1, r1) for _, c1, r1 in free}))
    return Unreachable(
        "formation", goal,
        f"{' / '.join(forms)} fits in none of the cells where '{goal.text}' holds "
        f"({cells_text(cells)}): at ({c},{r}) {names[f]}, {why_missing(mission, (c, r), names[f])}",
        cells, forms)


def _only_closes(mission: Mission, goal: Clause, target: np.ndarray, starts: list[StateKey]
                 ) -> Unreachable:
    culprits = []
    for rule in mission.only:
        kept = [r for r in mission.only if r is not rule]
        if (target & reachable(without_only(mission, kept), starts)).any():
            culprits.append(rule)
    rules = tuple(culprits) or mission.only
    cells = tuple(sorted(set().union(*(mission.region(r.region).cells for r in rules))))
    return Unreachable(
        "only", goal,
        f"{'; '.join(rule_text(r) for r in rules)} closes the way to '{goal.text}': "
        "without it the start reaches the goal", cells, (),
        rules)


def _component(free: set[Cell], seeds: Iterable[Cell]) -> dict[Cell, int]:
    """The free cells 4-connected to `seeds`, with their distance (in cells) from them."""
    seen = {s: 0 for s in seeds if s in free}
    work = deque(seen)
    while work:
        c, r = work.popleft()
        for _, (dx, dy) in DIRECTIONS:
            n = (c + dx, r + dy)
            if n in free and n not in seen:
                seen[n] = seen[c, r] + 1
                work.append(n)
    return seen


def _walls(mission: Mission, goal: Clause, target: np.ndarray, reach: np.ndarray
           ) -> Unreachable:
    grid = mission.grid
    free = set(grid.free_cells())
    goal_cells = {(int(c), int(r)) for _, c, r in zip(*np.nonzero(target), strict=True)}
    reached = {(int(c), int(r)) for _, c, r in zip(*np.nonzero(reach), strict=True)}
    pocket = _component(free, goal_cells)
    shown = cells_text(goal_cells)
    if pocket.keys() & reached:  # connected by free cells, but no formation gets through
        border = {(c + dx, r + dy) for c, r in reached for _, (dx, dy) in DIRECTIONS}
        border = (border & free) - reached
        nearest = min((pocket[g] for g in border), default=0)
        gap = sorted(g for g in border if pocket[g] == nearest)
        where = gap[0] if gap else min(pocket)
        why = "; ".join(f"{f}: {why_missing(mission, where, f)}"
                        for f in mission.formation_names if why_missing(mission, where, f))
        return Unreachable(
            "walls", goal,
            f"the passage toward '{goal.text}' ({shown}) is too narrow: the swarm reaches no "
            f"state beyond {cells_text(gap)}" + (f" (at ({where[0]},{where[1]}): {why})"
                                                 if why else ""),
            tuple(gap))
    walls = sorted({(c + dx, r + dy) for c, r in pocket for _, (dx, dy) in DIRECTIONS}
                   & grid.obstacles)
    return Unreachable(
        "walls", goal,
        f"'{goal.text}' holds only at {shown}, walled off from the start by obstacle cells "
        f"{cells_text(walls)}", tuple(walls))
