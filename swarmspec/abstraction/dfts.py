"""The deterministic finite transition system (DFTS) of a mission.

States are abstract states `(cell, formation)`; actions are "stay", a move to
a 4-neighbour cell keeping the formation, and a switch to another formation
in place. A state or transition exists only if the formation *fits*: every
robot's disc stays in free space at both ends and along the straight motion
(see `geometry.py`), and the mission's `only` rules allow the formation at
both cells. The rules are documented in docs/semantics.md.

Construction is vectorised: per formation, per move direction and per pair
of formations the set of relative cells the robots overlap is computed once
(a *stencil*), then tested against the padded obstacle map for every cell at
once with array shifts. The networkx graph (`to_networkx`) is built from the
same arrays and is the inspectable model behind `swarmspec graph`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmspec.abstraction import geometry as geo
from swarmspec.controller.program import State
from swarmspec.mission import OBSTACLE, Cell, Mission

DIRECTIONS: tuple[tuple[str, tuple[int, int]], ...] = (
    ("east", (1, 0)), ("north", (0, 1)), ("west", (-1, 0)), ("south", (0, -1)))
"""Move directions, in the fixed order used everywhere (ties, numbering)."""


@dataclass(frozen=True, eq=False)
class Dfts:
    """The DFTS as boolean arrays over (formation, column, row).

    `exists[f, c, r]`: state ((c, r), f) exists.
    `moves[f, d, c, r]`: the move from (c, r) in direction `DIRECTIONS[d]` keeping
    formation f exists (both end states exist too).
    `switches[f, g, c, r]`: the switch from f to g at (c, r) exists (f != g).
    Every existing state also has a "stay" self-loop.
    """

    mission: Mission
    formations: tuple[str, ...]
    exists: np.ndarray
    moves: np.ndarray
    switches: np.ndarray
    allowed: np.ndarray = field(repr=False)
    """`allowed[f, c, r]`: the `only` rules allow f at (c, r) (geometry aside)."""

    @property
    def columns(self) -> int:
        return int(self.exists.shape[1])

    @property
    def rows(self) -> int:
        return int(self.exists.shape[2])

    @property
    def num_states(self) -> int:
        return int(self.exists.sum())

    @property
    def num_edges(self) -> int:
        """Edges including one stay self-loop per state."""
        return int(self.exists.sum() + self.moves.sum() + self.switches.sum())

    def has_state(self, cell: Cell, formation: str) -> bool:
        c, r = cell
        if not (0 <= c < self.columns and 0 <= r < self.rows):
            return False
        if formation not in self.formations:
            return False
        return bool(self.exists[self.formations.index(formation), c, r])

    def has_edge(self, src: State, dst: State) -> bool:
        return edge_kind(self, src, dst) is not None

    def states(self) -> Iterator[State]:
        """Every state, sorted by formation index, then column, then row."""
        for f, c, r in zip(*np.nonzero(self.exists), strict=True):
            yield (int(c), int(r)), self.formations[f]

    def edge_kinds(self) -> Iterator[tuple[str, int, int, np.ndarray]]:
        """Every kind of non-stay edge, with the cells it leaves from: ("moves", f, k, cells)
        for direction k and ("switches", f, g, cells) for g != f; per formation f, the moves
        first. `edge_target` says where each goes."""
        n = len(self.formations)
        for f in range(n):
            for k in range(len(DIRECTIONS)):
                yield "moves", f, k, self.moves[f, k]
            for g in range(n):
                if g != f:
                    yield "switches", f, g, self.switches[f, g]

    @staticmethod
    def edge_target(kind: str, f: int, k: int) -> tuple[int, int, int]:
        """(formation, dc, dr) an edge of `edge_kinds`' kind (kind, f, k) leads to."""
        if kind == "moves":
            dx, dy = DIRECTIONS[k][1]
            return f, dx, dy
        return k, 0, 0

    def successors(self, state: State) -> list[tuple[str, State]]:
        """(action, next state) pairs in the fixed order: stay, moves, switches."""
        (c, r), name = state
        if not self.has_state((c, r), name):
            return []
        f = self.formations.index(name)
        out: list[tuple[str, State]] = [("stay", state)]
        for d, (dname, (dx, dy)) in enumerate(DIRECTIONS):
            if self.moves[f, d, c, r]:
                out.append((dname, ((c + dx, r + dy), name)))
        for g, gname in enumerate(self.formations):
            if self.switches[f, g, c, r]:
                out.append((f"switch {gname}", ((c, r), gname)))
        return out

    def labels(self, state: State) -> tuple[str, ...]:
        """Atomic propositions true in `state`: its regions and its formation, sorted."""
        cell, name = state
        regions = [n for n in self.mission.regions_of(cell) if n != OBSTACLE]
        return tuple(sorted({*regions, name}))

    def unusable_formations(self) -> tuple[str, ...]:
        """Formations that fit in no cell at all (declared but never usable)."""
        return tuple(name for f, name in enumerate(self.formations) if not self.exists[f].any())

    def to_networkx(self) -> Any:
        """The inspectable model (a networkx DiGraph): nodes (cell, formation) with
        `center`, `labels` and `offsets`; edges with an `action`."""
        import networkx as nx  # imported lazily: it costs 0.2 s at start-up
        graph = nx.DiGraph(mission=self.mission.name)
        grid = self.mission.grid
        for state in self.states():
            cell, name = state
            graph.add_node(state, center=grid.center(cell), labels=self.labels(state),
                           offsets=self.mission.formation(name).offsets)
        for state in list(graph.nodes):
            for action, nxt in self.successors(state):
                graph.add_edge(state, nxt, action=action)
        return graph


def _stencils(mission: Mission) -> tuple[list[frozenset[geo.Rel]],
                                          list[list[frozenset[geo.Rel]]],
                                          list[list[frozenset[geo.Rel]]]]:
    size, radius = mission.grid.cell_size, mission.params.radius
    forms = mission.formations
    state = [geo.box_stencil(geo.state_paths(f.offsets), radius, size) for f in forms]
    move = [[geo.box_stencil(geo.move_paths(f.offsets, (dx * size, dy * size)), radius, size)
             for _, (dx, dy) in DIRECTIONS] for f in forms]
    switch = [[geo.box_stencil(geo.switch_paths(f.offsets, g.offsets), radius, size)
               if f is not g else frozenset() for g in forms] for f in forms]
    return state, move, switch


def _clear(blocked: np.ndarray, pad: int, st: frozenset[geo.Rel], shape: tuple[int, int]
           ) -> np.ndarray:
    """For every cell: no cell of stencil `st` (relative to it) is blocked."""
    cols, rows = shape
    ok = np.ones(shape, dtype=bool)
    for dc, dr in st:
        ok &= ~blocked[pad + dc: pad + dc + cols, pad + dr: pad + dr + rows]
    return ok


def region_table(mission: Mission, name: str) -> np.ndarray:
    """`table[c, r]`: cell (c, r) is in region `name` (a bool array over the grid)."""
    grid = mission.grid
    table = np.zeros((grid.columns, grid.rows), dtype=bool)
    cells = [c for c in mission.region(name).cells if grid.contains(c)]
    if cells:
        cs, rs = np.array(cells).T
        table[cs, rs] = True
    return table


def allowed_by_only(mission: Mission) -> np.ndarray:
    """`allowed[f, c, r]`: no `only` rule forbids formation f at cell (c, r)."""
    grid = mission.grid
    allowed = np.ones((len(mission.formations), grid.columns, grid.rows), dtype=bool)
    for rule in mission.only:
        cells = [c for c in mission.region(rule.region).cells if grid.contains(c)]
        if not cells:
            continue
        cs, rs = np.array(cells).T
        for f, form in enumerate(mission.formations):
            if form.name not in rule.formations:
                allowed[f, cs, rs] = False
    return allowed


def build(mission: Mission) -> Dfts:
    grid = mission.grid
    cols, rows = grid.columns, grid.rows
    state_st, move_st, switch_st = _stencils(mission)
    everything = [*state_st, *(s for row in move_st for s in row),
                  *(s for row in switch_st for s in row)]
    pad = 1 + max((max(abs(dc), abs(dr)) for st in everything for dc, dr in st), default=0)
    blocked = np.ones((cols + 2 * pad, rows + 2 * pad), dtype=bool)
    free = np.ones((cols, rows), dtype=bool)
    for c, r in grid.obstacles:
        if grid.contains((c, r)):
            free[c, r] = False
    blocked[pad:pad + cols, pad:pad + rows] = ~free
    allowed = allowed_by_only(mission)
    n = len(mission.formations)
    exists = np.zeros((n, cols, rows), dtype=bool)
    for f in range(n):
        exists[f] = free & allowed[f] & _clear(blocked, pad, state_st[f], (cols, rows))
    moves = np.zeros((n, len(DIRECTIONS), cols, rows), dtype=bool)
    for f in range(n):
        for d, (_, (dx, dy)) in enumerate(DIRECTIONS):
            target = np.zeros((cols, rows), dtype=bool)
            # target[c, r] = exists[f, c + dx, r + dy]
            src_c = slice(max(0, -dx), cols - max(0, dx))
            src_r = slice(max(0, -dy), rows - max(0, dy))
            dst_c = slice(max(0, dx), cols - max(0, -dx))
            dst_r = slice(max(0, dy), rows - max(0, -dy))
            target[src_c, src_r] = exists[f, dst_c, dst_r]
            moves[f, d] = exists[f] & target & _clear(blocked, pad, move_st[f][d], (cols, rows))
    switches = np.zeros((n, n, cols, rows), dtype=bool)
    for f in range(n):
        for g in range(n):
            if f != g:
                switches[f, g] = (exists[f] & exists[g]
                                  & _clear(blocked, pad, switch_st[f][g], (cols, rows)))
    return Dfts(mission, mission.formation_names, exists, moves, switches, allowed)


def edge_kind(dfts: Dfts, src: State, dst: State) -> str | None:
    """The action name of the edge src -> dst, or None if there is no such edge."""
    if not dfts.has_state(*src):
        return None
    for action, nxt in dfts.successors(src):
        if nxt == dst:
            return action
    return None
