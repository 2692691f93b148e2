"""Keep only the abstract moves the refinement QP can carry out (the paper's pruning).

The DFTS admits a move when the robots fit (geometry); that does not yet mean
the QP of Sec. III-C brings the swarm there within `settle_time`: all the
fixed-time CLFs share one slack, so a formation switch in which robots must
pass each other inside a tight box can be infeasible, and the controller then
stops. The paper resolves this by pruning such transitions from the abstraction
("waypoints leading to the infeasible QP are recognized as infeasible
transitions and eliminated"). This stage does it by simulation, with the very
QP and free-space box the generated controller uses:

1. for each kind of move (formation f -> g, direction), simulate it once from the
   nominal configuration inside the *tightest* box, the robots' own bounding box
   (as if every neighbouring cell were an obstacle); if the swarm settles within
   `settle_time` without a QP failure, every move of that kind is kept;
2. if it does not settle even with no box at all (free space), every move of that
   kind is dropped;
3. otherwise simulate each distinct box of that kind (the box depends only on the
   cells around the move) and drop the moves whose box fails.

Steps 1 and 2 assume that what succeeds in a box succeeds in any larger one;
the end-to-end tests check the generated controllers on every spec.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace

import numpy as np

from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction.dfts import DIRECTIONS, Dfts
from swarmspec.controller.program import Box
from swarmspec.controller.qp import FormationQp, reached
from swarmspec.mission import Mission

DT = 0.02
"""Time step of the check [s]: the barriers are exact in discrete time up to 1/max_barrier_rate."""
SLACK = 1.05
"""A move passes if it settles within SLACK x settle_time (discretisation allowance)."""
STOPPED = 1e-9
"""Speed [m/s] below which a swarm that has not arrived is stuck for good."""

State = tuple[tuple[int, int], str]


@dataclass(frozen=True)
class Pruned:
    """What the stage removed, for reports and `why_missing_edge`."""

    edges: tuple[tuple[State, State], ...]
    simulations: int


def nominal(mission: Mission, state: State) -> np.ndarray:
    """Robot positions (r, 2) of an abstract state: the cell's centre plus the offsets."""
    cell, formation = state
    return mission.grid.place(cell, mission.formation(formation).offsets)


def move_box(mission: Mission, a: State, b: State, grow: bool = True) -> Box:
    """The obstacle-free box the controller keeps the robots in during the move a -> b."""
    points = np.vstack([nominal(mission, a), nominal(mission, b)])
    return mission.grid.move_box(points, mission.params.radius, grow)


class _Simulator:
    """Runs one abstract move with the controller's QP; remembers every answer."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.params = mission.params
        self.qp = FormationQp(self.params)
        self.runs = 0
        self._seen: dict[tuple[object, ...], bool] = {}

    def settles(self, a: State, b: State, box: Box | None) -> bool:
        """Does the swarm get from a's nominal configuration to b inside `box` (None: free
        space) within the settle time?"""
        centre = self.mission.grid.center(a[0])
        where = () if box is None else tuple(
            np.round(np.subtract(box, (*centre, *centre)), 9))
        key = (a[1], b[1], b[0][0] - a[0][0], b[0][1] - a[0][1], box is None, *where)
        if key not in self._seen:
            self._seen[key] = self._simulate(a, b, box)
        return self._seen[key]

    def _simulate(self, a: State, b: State, box: Box | None) -> bool:
        self.runs += 1
        params = self.params
        x = nominal(self.mission, a)
        waypoint = self.mission.grid.center(b[0])
        offsets = np.asarray(self.mission.formation(b[1]).offsets, dtype=float)
        for _ in range(int(SLACK * params.settle_time / DT) + 1):
            if reached(x, waypoint, offsets, params.goal_tolerance,
                       params.formation_tolerance):
                return True
            result = self.qp.solve(x, waypoint, offsets, box)
            if not result.ok or not np.abs(result.u).max() > STOPPED:
                return False  # a failed QP, or a deadlock: u = k(x) = 0 keeps x where it is
            x = x + DT * result.u
        return False


def _kinds(d: Dfts) -> list[tuple[str, int, int, np.ndarray]]:
    """(array name, f, d-or-g, cells) for every kind of non-stay move present."""
    kinds = []
    n = len(d.formations)
    for f in range(n):
        for k in range(len(DIRECTIONS)):
            kinds.append(("moves", f, k, d.moves[f, k]))
        for g in range(n):
            if g != f:
                kinds.append(("switches", f, g, d.switches[f, g]))
    return [k for k in kinds if k[3].any()]


def _ends(d: Dfts, kind: str, f: int, k: int, c: int, r: int) -> tuple[State, State]:
    name = d.formations[f]
    if kind == "moves":
        dx, dy = DIRECTIONS[k][1]
        return ((c, r), name), ((c + dx, r + dy), name)
    return ((c, r), name), ((c, r), d.formations[k])


def prune(mission: Mission, d: Dfts) -> tuple[Dfts, Pruned]:
    """The DFTS without the moves the QP cannot carry out in fixed time."""
    sim = _Simulator(mission)
    moves, switches = d.moves.copy(), d.switches.copy()
    arrays = {"moves": moves, "switches": switches}
    removed: list[tuple[State, State]] = []
    for kind, f, k, cells in _kinds(d):
        cs, rs = np.nonzero(cells)
        a, b = _ends(d, kind, f, k, int(cs[0]), int(rs[0]))
        if sim.settles(a, b, move_box(mission, a, b, grow=False)):
            continue
        if not sim.settles(a, b, None):  # fails even with no obstacle at all
            kept = np.zeros_like(cells)
        else:
            kept = np.array(cells)
            for c, r in zip(cs.tolist(), rs.tolist(), strict=True):
                a, b = _ends(d, kind, f, k, c, r)
                kept[c, r] = sim.settles(a, b, move_box(mission, a, b))
        arrays[kind][f, k] = kept
        dropped = np.nonzero(cells & ~kept)
        removed += [_ends(d, kind, f, k, c, r)
                    for c, r in zip(dropped[0].tolist(), dropped[1].tolist(), strict=True)]
    pruned = replace(d, moves=moves, switches=switches)
    return pruned, Pruned(tuple(sorted(removed)), sim.runs)


@dataclass(frozen=True)
class Abstraction:
    """The abstraction synthesis solves: the geometric DFTS pruned by the QP stage."""

    geometric: Dfts
    dfts: Dfts
    pruned: Pruned
    timings: dict[str, float]
    """Wall time of building ("dfts") and pruning ("qp feasibility") it, in seconds."""


def abstract(mission: Mission, geometric: Dfts | None = None) -> Abstraction:
    """The geometric DFTS (built here unless given) and its QP-feasible part."""
    timings = {}
    t0 = time.perf_counter()
    if geometric is None:
        geometric = dfts_mod.build(mission)
        timings["dfts"] = round(time.perf_counter() - t0, 4)
    t1 = time.perf_counter()
    d, pruned = prune(mission, geometric)
    timings["qp feasibility"] = round(time.perf_counter() - t1, 4)
    return Abstraction(geometric, d, pruned, timings)


def feasible_dfts(mission: Mission) -> tuple[Dfts, Pruned]:
    """The abstraction synthesis uses: the geometric DFTS, pruned by the QP."""
    a = abstract(mission)
    return a.dfts, a.pruned
