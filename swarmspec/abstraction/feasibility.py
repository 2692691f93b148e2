"""Keep only the abstract moves the generated controller carries out (the paper's pruning).

The DFTS admits a move when the robots fit (geometry); that does not yet mean the QP of
Sec. III-C brings the swarm there within `settle_time` from wherever the runtime hands the
move over. The paper prunes such transitions ("waypoints leading to the infeasible QP are
recognized as infeasible transitions and eliminated") and repeats "until all transitions in
a synthesized strategy ensure the feasibility of the QP". This stage does both, with the
controller's own code (`controller.runtime.Refinement`, through `moves.MoveChecker`):

1. `prune`, before synthesis: every move a -> b of the DFTS is simulated from each worst-case
   arrival at a that lies inside the move's own box (then the box hand-over is immediate and
   nothing else matters); a move that does not arrive within `settle_time` from one of them
   is dropped;
2. `verify`, after synthesis: for every move the strategy uses, the boxes that can still be
   in force when the swarm arrives at a (those of the strategy's moves into a) are known;
   the arrivals outside the move's own box are simulated with that box, and must also hand
   over to the new box before arriving;
3. `refine` drops what `verify` rejects and synthesizes again, until nothing fails.

The soundness argument (which starts, why the box shortcut is exact) is docs/semantics.md.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from enum import StrEnum
from typing import Any, Protocol, TypeVar

import numpy as np

from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction import moves
from swarmspec.abstraction.dfts import DIRECTIONS, Dfts
from swarmspec.abstraction.moves import MoveChecker, Outcome, Start, worst_starts
from swarmspec.abstraction.outcomes import OutcomeStore, Stored
from swarmspec.controller.program import (
    NOT_ADMISSIBLE,
    Box,
    Cell,
    Edge,
    State,
    cells_overlapping,
    disc_bounds,
)
from swarmspec.controller.runtime import slot_assignment
from swarmspec.mission import Mission


class FailureReason(StrEnum):
    """Why the QP stage dropped a move; the value is the word reports and JSON show."""

    SLOW = "slow"
    """The swarm does not arrive within settle_time."""
    STUCK = "stuck"
    """The controller stops, or the swarm stands still, before arriving."""
    HANDOVER = "handover"
    """The swarm arrives without handing over to the move's box: some robot never entered it."""


@dataclass(frozen=True)
class Failure:
    """Why a move was dropped: the first worst-case start it failed from."""

    start: str
    """The start in words (`moves.Start.describe`)."""
    outcome: Outcome
    context: bool = False
    """Found by `verify`, with the box of a move into the source state still in force."""
    origin: Start | None = None
    """The start itself."""

    @property
    def reason(self) -> FailureReason:
        if self.outcome.stuck:
            return FailureReason.STUCK
        if self.outcome.arrived is not None and not self.outcome.handover:
            return FailureReason.HANDOVER
        return FailureReason.SLOW


@dataclass(frozen=True)
class Pruned:
    """What the stage removed, for reports and explanations."""

    edges: tuple[Edge, ...]
    simulations: int
    failures: tuple[Failure, ...] = ()
    """One per edge, in the order of `edges`."""
    rounds: int = 0
    """How many times `refine` synthesized again after `verify` dropped moves."""
    reshuffled: int = 0
    """Switches kept in which the robot-to-slot assignment differs from robot i in slot i."""
    recovered: int = 0
    """Of those, the switches the fixed numbering (robot i in slot i) would drop."""


class _Moves:
    """The kinds of non-stay moves of a DFTS and their ends."""

    @staticmethod
    def kinds(d: Dfts) -> list[tuple[str, int, int, np.ndarray]]:
        """(array name, f, d-or-g, cells) for every kind of non-stay move present."""
        return [k for k in d.edge_kinds() if k[3].any()]

    @staticmethod
    def ends(d: Dfts, kind: str, f: int, k: int, c: int, r: int) -> Edge:
        g, dx, dy = d.edge_target(kind, f, k)
        return ((c, r), d.formations[f]), ((c + dx, r + dy), d.formations[g])


def _direction(a: State, b: State) -> tuple[float, float] | None:
    (c0, r0), (c1, r1) = a[0], b[0]
    return None if (c0, r0) == (c1, r1) else (float(c1 - c0), float(r1 - r0))


class Feasibility:
    """The checks of this stage for one mission, sharing one `MoveChecker` (and its cache)
    between `prune` and every round of `verify`."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.checker = MoveChecker(mission, OutcomeStore.for_mission(mission))
        self._starts: dict[tuple[object, ...], list[Start]] = {}
        self._failures: dict[tuple[object, ...], Failure | None] = {}
        """Per kind of move, boxes and which starts lie in them: the first failure."""
        self._groups: dict[tuple[object, ...], Failure | None] = {}
        """The same per group of `_by_surroundings`."""

    def failure(self, a: State, b: State, old: Box | None) -> Failure | None:
        """The first worst-case start the move a -> b fails from, or None. `old`: the box in
        force at arrival (None: only the starts inside the move's own box)."""
        direction = _direction(a, b)
        key = (a[1], b[1], direction)
        starts = self.starts(a, b)
        new = self.checker.box(a, b)
        # Every outcome below is remembered by the move's kind, the start and the boxes
        # relative to the cell (`MoveChecker.outcome`); what else decides the loop is which
        # starts lie inside which box. Moves equal in all of that fail from the same start.
        within = self.checker.inside_each(a, starts, new)
        if old is not None:
            within += self.checker.inside_each(a, starts, old)
        boxes = self.checker.relative(a, new if old is None else old, new)
        memo = (*key, old is None, *boxes, within.hex())
        if memo not in self._failures:
            known, found = _decoded(self.checker.store.get("failure", memo), starts)
            if not known:
                found = self._first_failure(a, b, old, starts, direction)
                self.checker.store.put("failure", memo, _encoded(found))
            self._failures[memo] = found
        return self._failures[memo]

    def group_failure(self, a: State, b: State, around: str) -> Failure | None:
        """`failure(a, b, None)` for a move of a group of `_by_surroundings`: remembered by
        the kind of move and the blocked cells `around` it (which decide its box), which
        spares computing the box."""
        group = (a[1], b[1], _direction(a, b), around)  # names: indices depend on the order
        if group not in self._groups:
            known, found = _decoded(self.checker.store.get("group", group), self.starts(a, b))
            if not known:
                found = self.failure(a, b, None)
                self.checker.store.put("group", group, _encoded(found))
            self._groups[group] = found
        return self._groups[group]

    def reassigns(self, a: State, b: State) -> bool:
        """The switch a -> b, from a's nominal positions, takes some robot i to another slot
        than i (`runtime.slot_assignment`). Remembered in the store: it depends on the
        formations alone, and a warm check then needs no scipy."""
        key = (a[1], b[1])
        stored = self.checker.store.get("assignment", key)
        if isinstance(stored, list) and len(stored) == 1 and isinstance(stored[0], bool):
            return stored[0]
        identity = tuple(range(self.mission.params.robots))
        slots = np.asarray(self.mission.formation(b[1]).offsets, dtype=float)
        nominal = self.checker.refinement.nominal(a)
        found = slot_assignment(nominal, slots, identity) != identity
        self.checker.store.put("assignment", key, [found])
        return found

    def starts(self, a: State, b: State) -> list[Start]:
        """`moves.worst_starts` of a -> b, one list per kind of move."""
        key = (a[1], b[1], _direction(a, b))
        if key not in self._starts:
            self._starts[key] = worst_starts(self.mission, a, b)
        return self._starts[key]

    def save(self) -> None:
        """Keep the outcomes simulated so far for later runs (`outcomes.OutcomeStore`)."""
        self.checker.store.save()

    def _first_failure(self, a: State, b: State, old: Box | None, starts: list[Start],
                       direction: tuple[float, float] | None) -> Failure | None:
        new = self.checker.box(a, b)
        for start in starts:
            if old is not None and self.checker.inside(a, start, new):
                continue  # the hand-over is immediate: decided before synthesis
            outcome = self.checker.outcome(a, b, start, old)
            if outcome is not None and not outcome.ok(self.checker.limit):
                return Failure(start.describe(direction), outcome, old is not None, start)
        return None


def _encoded(failure: Failure | None) -> Stored:
    """A verdict as JSON data: [] for "no start fails"."""
    if failure is None:
        return []
    origin = failure.origin or Start((0.0, 0.0), "none")
    return [failure.start, moves.encoded(failure.outcome), failure.context,
            list(origin.offset), origin.deformation]


def _decoded(stored: Stored | None, starts: list[Start]) -> tuple[bool, Failure | None]:
    """(known, verdict) from what `_encoded` wrote; not known when nothing (or something
    damaged, or a start not among `starts`) was stored."""
    if stored == []:
        return True, None
    if not isinstance(stored, list) or len(stored) != 5:
        return False, None
    start, outcome, context, offset, deformation = stored
    found = moves.decoded(outcome)  # type: ignore[arg-type]  # untrusted JSON: decoded checks it
    if found is None or not isinstance(start, str) or not isinstance(context, bool) \
            or not isinstance(deformation, str) or not isinstance(offset, list) \
            or len(offset) != 2 or not all(isinstance(v, (int, float)) for v in offset):
        return False, None
    origin = Start((float(offset[0]), float(offset[1])), deformation)
    return origin in starts, Failure(start, found, context, origin)


def _by_surroundings(mission: Mission, d: Dfts, kind: str, f: int, k: int, cs: np.ndarray,
                     rs: np.ndarray) -> list[tuple[int, np.ndarray, str]]:
    """The moves of one kind (at cells cs, rs) grouped by the blocked cells around them:
    (index of the first, indices of all, the blocked cells as hex) per group. `move_box`
    reads only the cells its grown box overlaps, the same cells relative to the move for
    every move of a kind, so it is the same box (relative to the cell) for every move of a
    group."""
    grid = mission.grid
    a, b = _Moves.ends(d, kind, f, k, int(cs[0]), int(rs[0]))
    ends = [mission.grid.place(s[0], mission.formation(s[1]).offsets) for s in (a, b)]
    x0, y0, x1, y1 = disc_bounds(np.vstack(ends), mission.params.radius)
    size = grid.cell_size
    columns, rows = cells_overlapping((x0 - size, y0 - size, x1 + size, y1 + size), size)
    dcs = [c - int(cs[0]) for c in columns]
    drs = [r - int(rs[0]) for r in rows]
    pad = max(abs(v) for v in (*dcs, *drs)) + 1
    blocked = np.ones((grid.columns + 2 * pad, grid.rows + 2 * pad), dtype=bool)  # outside
    blocked[pad:-pad, pad:-pad] = False
    for c, r in grid.obstacles:
        blocked[c + pad, r + pad] = True
    window = np.stack([blocked[cs + dc + pad, rs + dr + pad] for dc in dcs for dr in drs],
                      axis=1)
    if window.shape[1] <= 62:
        # one integer per move, first cell the most significant bit: the groups come in
        # the order of the windows' bit strings, as np.unique(axis=0) orders packed rows
        weights = np.left_shift(1, np.arange(window.shape[1] - 1, -1, -1, dtype=np.int64))
        _, first, inverse = np.unique(window.astype(np.int64) @ weights, return_index=True,
                                      return_inverse=True)
    else:
        _, first, inverse = np.unique(np.packbits(window, axis=1), axis=0, return_index=True,
                                      return_inverse=True)
    inverse = inverse.ravel()
    members = np.split(np.argsort(inverse, kind="stable"),
                       np.cumsum(np.bincount(inverse, minlength=len(first)))[:-1])
    signature = np.packbits(window[first], axis=1)
    return [(int(i), same, bytes(sig).hex())
            for i, same, sig in zip(first, members, signature, strict=True)]


def prune(mission: Mission, d: Dfts, feasibility: Feasibility | None = None
          ) -> tuple[Dfts, Pruned]:
    """The DFTS without the moves the controller does not carry out within settle_time from
    the worst-case arrivals inside each move's own box (checked once per kind of move and
    surroundings: the outcome depends on nothing else)."""
    check = feasibility or Feasibility(mission)
    moves, switches = d.moves.copy(), d.switches.copy()
    arrays = {"moves": moves, "switches": switches}
    removed: list[tuple[Edge, Failure]] = []
    for kind, f, k, cells in _Moves.kinds(d):
        kept = np.array(cells)
        cs, rs = np.nonzero(cells)
        for first, same, around in _by_surroundings(mission, d, kind, f, k, cs, rs):
            a, b = _Moves.ends(d, kind, f, k, int(cs[first]), int(rs[first]))
            why = check.group_failure(a, b, around)
            if why is None:
                continue
            kept[cs[same], rs[same]] = False
            removed += [(_Moves.ends(d, kind, f, k, int(c), int(r)), why)
                        for c, r in zip(cs[same], rs[same], strict=True)]
        arrays[kind][f, k] = kept
    removed.sort(key=lambda item: item[0])
    pruned = replace(d, moves=moves, switches=switches)
    return pruned, Pruned(tuple(e for e, _ in removed), check.checker.runs,
                          tuple(w for _, w in removed))


class StrategyLike(Protocol):
    """What this stage reads of `synthesis.strategy.Strategy`: the node -> abstract state
    table, the start nodes and each node's successors."""

    @property
    def outputs(self) -> Sequence[State]: ...

    @property
    def initial(self) -> Sequence[tuple[Cell, int]]: ...

    def successors(self, node: int) -> Sequence[int]: ...


def arrival_boxes(feasibility: Feasibility, strategy: StrategyLike) -> list[set[Box]]:
    """Per strategy node: the boxes that can be in force when the swarm has reached its
    state. At the start the stay's box; after a move a -> b that move's box (`verify` checks
    that the hand-over happened); a stay keeps the box it had."""
    checker = feasibility.checker
    boxes: list[set[Box]] = [set() for _ in strategy.outputs]
    work = []
    for _, node in strategy.initial:
        state = strategy.outputs[node]
        boxes[node].add(checker.box(state, state))
        work.append(node)
    while work:
        m = work.pop()
        a = strategy.outputs[m]
        for n in set(strategy.successors(m)) - {NOT_ADMISSIBLE}:
            b = strategy.outputs[n]
            new = set(boxes[m]) if b == a else {checker.box(a, b)}
            if not new <= boxes[n]:
                boxes[n] |= new
                work.append(n)
    return boxes


def verify(feasibility: Feasibility, strategy: StrategyLike) -> dict[Edge, Failure]:
    """The moves the strategy uses that fail from an arrival outside their own box, with the
    box of a move into their source state in force."""
    failed: dict[Edge, Failure] = {}
    boxes = arrival_boxes(feasibility, strategy)
    for m, a in enumerate(strategy.outputs):
        for n in sorted(set(strategy.successors(m)) - {NOT_ADMISSIBLE}):
            b = strategy.outputs[n]
            if a == b or (a, b) in failed:
                continue
            for old in sorted(boxes[m]):
                why = feasibility.failure(a, b, old)
                if why is not None:
                    failed[a, b] = why
                    break
    return failed


def without(d: Dfts, edges: Iterable[Edge]) -> Dfts:
    """The DFTS with these moves (and switches) removed."""
    moves, switches = d.moves.copy(), d.switches.copy()
    names = d.formations
    for ((c0, r0), f0), ((c1, r1), f1) in edges:
        f = names.index(f0)
        if f0 == f1:
            k = next(i for i, (_, step) in enumerate(DIRECTIONS) if step == (c1 - c0, r1 - r0))
            moves[f, k, c0, r0] = False
        else:
            switches[f, names.index(f1), c0, r0] = False
    return replace(d, moves=moves, switches=switches)


@dataclass(frozen=True)
class Abstraction:
    """The abstraction synthesis solves: the geometric DFTS pruned by the QP stage."""

    geometric: Dfts
    dfts: Dfts
    pruned: Pruned
    timings: dict[str, float]
    """Wall time of building ("dfts") and pruning ("qp feasibility") it, in seconds."""
    feasibility: Feasibility | None = field(default=None, compare=False, repr=False)
    """The checks (and their cache), for `refine`."""


def recovered_switches(mission: Mission, d: Dfts) -> tuple[int, int]:
    """(reshuffled, recovered): the switches of `d` whose nominal robot-to-slot assignment is
    not robot i in slot i, and those of them the fixed numbering drops (they fail, with robot
    i steered to slot i, from a worst-case start inside their box)."""
    fixed = Feasibility(replace(mission, params=replace(mission.params, assignment="fixed")))
    reshuffled = recovered = 0
    for kind, f, g, cells in _Moves.kinds(d):
        if kind != "switches":
            continue
        cs, rs = np.nonzero(cells)
        a, b = _Moves.ends(d, kind, f, g, int(cs[0]), int(rs[0]))
        if not fixed.reassigns(a, b):
            continue
        reshuffled += len(cs)
        for first, same, around in _by_surroundings(mission, d, kind, f, g, cs, rs):
            a, b = _Moves.ends(d, kind, f, g, int(cs[first]), int(rs[first]))
            failed = fixed.group_failure(a, b, around) is not None
            recovered += len(same) if failed else 0
    fixed.save()
    return reshuffled, recovered


def abstract(mission: Mission, geometric: Dfts | None = None) -> Abstraction:
    """The geometric DFTS (built here unless given) and its QP-feasible part."""
    timings = {}
    t0 = time.perf_counter()
    if geometric is None:
        geometric = dfts_mod.build(mission)
        timings["dfts"] = round(time.perf_counter() - t0, 4)
    t1 = time.perf_counter()
    check = Feasibility(mission)
    d, pruned = prune(mission, geometric, check)
    if mission.params.assignment == "optimal":
        reshuffled, recovered = recovered_switches(mission, d)
        pruned = replace(pruned, reshuffled=reshuffled, recovered=recovered)
    check.save()
    timings["qp feasibility"] = round(time.perf_counter() - t1, 4)
    return Abstraction(geometric, d, pruned, timings, check)


class Solved(Protocol):
    """What `refine` needs of a synthesis result."""

    @property
    def realizable(self) -> bool: ...

    @property
    def strategy(self) -> Any: ...


Result = TypeVar("Result", bound=Solved)


def refine(abstraction: Abstraction, solve: Callable[[Abstraction], Result]
           ) -> tuple[Abstraction, Result]:
    """The paper's loop: solve, check every move the strategy uses from its worst-case
    starts, drop those that fail, solve again, until no used move fails."""
    check = abstraction.feasibility or Feasibility(abstraction.geometric.mission)
    result = solve(abstraction)
    rounds = 0
    while result.realizable and result.strategy is not None:
        t0 = time.perf_counter()
        failed = verify(check, result.strategy)
        seconds = time.perf_counter() - t0
        timings = dict(abstraction.timings)
        timings["verify"] = round(timings.get("verify", 0.0) + seconds, 4)
        if not failed:
            abstraction = replace(abstraction, timings=timings)
            break
        rounds += 1
        old = abstraction.pruned
        edges = dict(zip(old.edges, old.failures, strict=True)) | failed
        order = sorted(edges)
        abstraction = replace(
            abstraction, dfts=without(abstraction.dfts, failed), timings=timings,
            pruned=Pruned(tuple(order), check.checker.runs, tuple(edges[e] for e in order),
                          rounds, old.reshuffled, old.recovered))
        result = solve(abstraction)
    check.save()
    return abstraction, result


def feasible_dfts(mission: Mission) -> tuple[Dfts, Pruned]:
    """The abstraction synthesis uses before `refine`: the geometric DFTS, pruned."""
    a = abstract(mission)
    return a.dfts, a.pruned
