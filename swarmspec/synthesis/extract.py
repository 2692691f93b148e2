"""Strategy extraction (the GR(1) construction of Bloem et al. 2012), inputs kept symbolic.

A node is (DFTS state, goal j). Its move is a function of the inputs it was
entered with (v) and the new inputs (v'), computed as BDDs over the input
bits only, from what either engine provides (`Solved`: the winning inputs at
a state and its rank classes per goal):

- if v satisfies goal j, the goal advances to j+1 and the successor is the
  move into Z of lowest rank toward goal j+1;
- otherwise it is a move of strictly lower rank toward goal j, or, in an X
  layer (the environment is violating its liveness there), one that stays in
  that X layer (the lowest such assumption);
- ties: lowest rank, then stay, then moves east, north, west, south, then
  switches in formation order.

Entering a state credits the goals that already hold there: the goal recorded
is the first one, from the pursued one on, not yet satisfied (unchanged if all
hold). Nodes are found by a worklist that also collects, per node, the inputs
it can be entered with; the move is then written as a decision diagram over
the inputs (`Decisions`) in which inputs the node is never entered with are
don't-cares. Nodes are numbered breadth-first from the start cells, choices
in the order they are first met, so the same mission always yields the same
strategy. No step enumerates input valuations.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol, TypeVar, cast

from swarmspec.abstraction.dfts import DIRECTIONS, Dfts
from swarmspec.controller.program import StateKey, choice_ref
from swarmspec.mission import Cell, Mission
from swarmspec.synthesis.bdd import Node
from swarmspec.synthesis.bdd_game import Formulas
from swarmspec.synthesis.result import InternalError
from swarmspec.synthesis.strategy import ENTERED, NEW, NOT_ADMISSIBLE, Strategy

T = TypeVar("T")

NodeKey = tuple[StateKey, int]
"""(state, goal) of a strategy node."""


class Solved(Protocol):
    """What extraction reads from a solved game (explicit or symbolic)."""

    def winning(self, state: StateKey) -> Node:
        """The current inputs with which `state` is winning (a BDD over input bits)."""

    def ranks(self, goal: int, state: StateKey) -> list[tuple[int, int, Node]]:
        """(rank, X mask, current inputs) classes of `state` in the layers of `goal`."""


def successors(dfts: Dfts, state: StateKey) -> list[StateKey]:
    """DFTS successors in the tie order: stay, east, north, west, south, switches."""
    f, c, r = state
    out = [state]
    for k, (_, (dx, dy)) in enumerate(DIRECTIONS):
        if dfts.moves[f, k, c, r]:
            out.append((f, c + dx, r + dy))
    for g in range(len(dfts.formations)):
        if g != f and dfts.switches[f, g, c, r]:
            out.append((g, c, r))
    return out


class Cofactors:
    """The clauses and the solution read at single states, over input bits (memoised)."""

    def __init__(self, clauses: Formulas, solved: Solved) -> None:
        self.space = clauses.space
        self.bdd = self.space.bdd
        self.clauses, self.solved = clauses, solved
        current = self.space.all_bits(self.space.inputs)
        self.current_bits = current
        self.to_next = {b: b + "'" for b in current}
        self.to_current = {b + "'": b for b in current}
        self._memo: dict[tuple[object, ...], object] = {}
        """Cofactors and rank classes by kind and state (`_cached` keeps each key's type)."""

    def state_bits(self, state: StateKey, primed: bool = False) -> dict[str, bool]:
        return self.space.state_bits(*state, primed)

    def _cached(self, key: tuple[object, ...], make: Callable[[], T]) -> T:
        if key not in self._memo:
            self._memo[key] = make()
        return cast(T, self._memo[key])

    def next_inputs(self, u: Node) -> Node:
        return self.bdd.let(self.to_next, u) if self.to_next else u

    def winning(self, state: StateKey) -> Node:
        return self._cached(("w", state), lambda: self.solved.winning(state))

    def winning_next(self, state: StateKey) -> Node:
        return self._cached(("w'", state), lambda: self.next_inputs(self.winning(state)))

    def ranks(self, goal: int, state: StateKey) -> list[tuple[int, int, Node]]:
        return self._cached(("r", goal, state), lambda: self.solved.ranks(goal, state))

    def ranks_next(self, goal: int, state: StateKey) -> list[tuple[int, int, Node]]:
        return self._cached(("r'", goal, state), lambda: [
            (r, m, self.next_inputs(u)) for r, m, u in self.ranks(goal, state)])

    def goal(self, goal: int, state: StateKey) -> Node:
        return self._cached(("g", goal, state), lambda: self.bdd.let(
            self.state_bits(state), self.clauses.sys_goals[goal]))

    def goal_next(self, goal: int, state: StateKey) -> Node:
        return self._cached(("g'", goal, state), lambda: self.next_inputs(self.goal(goal, state)))

    def admissible(self, state: StateKey) -> Node:
        """(inputs, next inputs) the safety assumptions allow at `state`."""
        return self._cached(("a", state), lambda: self.bdd.let(
            self.state_bits(state), self.clauses.env_safety))

    def allowed(self, state: StateKey, nxt: StateKey) -> Node:
        """(inputs, next inputs) with which the safety guarantees allow the move."""
        if self.clauses.sys_safety == self.bdd.true:
            return self.bdd.true
        return self._cached(("s", state, nxt), lambda: self.bdd.let(
            {**self.state_bits(state), **self.state_bits(nxt, True)}, self.clauses.sys_safety))

    def initial(self, state: StateKey) -> Node:
        return self.bdd.let(self.state_bits(state), self.clauses.init_inputs)

    def entered(self, region: Node, entered: Node) -> Node:
        """The next inputs of `region` from inputs in `entered`, as current inputs."""
        inputs = self.bdd.exist(self.current_bits, region & entered)
        return self.bdd.let(self.to_current, inputs) if self.to_current else inputs


Target = NodeKey | int
"""A node, or NOT_ADMISSIBLE."""
Regions = dict[Target, Node]
"""Target -> the (inputs, next inputs) that lead there."""


@dataclass(frozen=True)
class Row:
    """A choice of `Decisions`, by its row number there."""

    index: int


Structure = Target | Row
Test = tuple[int, int, tuple[Structure, ...]]
"""(input index, ENTERED or NEW, one structure per value)."""


class Moves:
    """The move function of every node, as regions over (inputs, next inputs)."""

    def __init__(self, dfts: Dfts, cof: Cofactors) -> None:
        self.dfts, self.cof = dfts, cof
        self.goals = len(cof.clauses.sys_goals)
        self._memo: dict[NodeKey, Regions] = {}

    def credit(self, out: Regions, region: Node, state: StateKey, mode: int) -> None:
        """Add `region` toward `state`, its goal advanced past the goals already met there."""
        bdd = self.cof.bdd
        found = bdd.false
        for k in range(self.goals):
            c = (mode + k) % self.goals
            sel = region & ~self.cof.goal_next(c, state) & ~found
            found |= sel
            if sel != bdd.false:
                _add(out, (state, c), sel)
        rest = region & ~found
        if rest != bdd.false:
            _add(out, (state, mode), rest)

    def of(self, node: NodeKey) -> Regions:
        if node not in self._memo:
            self._memo[node] = self._compute(node)
        return self._memo[node]

    def _compute(self, node: NodeKey) -> Regions:
        state, j = node
        cof, bdd = self.cof, self.cof.bdd
        win = cof.winning(state)
        remaining = cof.admissible(state) & win
        out: Regions = {}
        nxt = successors(self.dfts, state)
        at_goal = cof.goal(j, state) & win
        jn = (j + 1) % self.goals
        if at_goal != bdd.false:
            cands = sorted({(r, o, s) for o, s in enumerate(nxt) for r, _, _ in
                            cof.ranks_next(jn, s)})
            remaining = self._assign(out, state, remaining, at_goal, jn, cands, None)
        for rank, mask, inputs in cof.ranks(j, state):
            src = inputs & win & ~at_goal
            if src == bdd.false:
                continue
            low = mask & -mask
            cands = sorted({(r, o, s) for o, s in enumerate(nxt)
                            for r, m, _ in cof.ranks_next(j, s)
                            if r < rank or (r == rank and m & low)})
            remaining = self._assign(out, state, remaining, src, j, cands, (rank, low))
        if remaining != bdd.false:
            raise InternalError(f"no strategy move from state {state} for goal {j}")
        na = win & ~cof.admissible(state)
        if na != bdd.false:
            _add(out, NOT_ADMISSIBLE, na)
        return out

    def _assign(self, out: Regions, state: StateKey, remaining: Node, src: Node, goal: int,
                cands: list[tuple[int, int, StateKey]], progress: tuple[int, int] | None
                ) -> Node:
        """Give each (inputs, next inputs) in `remaining & src` its first candidate; the
        successor pursues `goal`."""
        cof, bdd = self.cof, self.cof.bdd
        for r, _, s in cands:
            if remaining & src == bdd.false:
                break
            classes = [u for rr, m, u in cof.ranks_next(goal, s) if rr == r and (
                progress is None or r < progress[0] or m & progress[1])]
            target = bdd.false
            for u in classes:
                target |= u
            region = remaining & src & cof.allowed(state, s) & target & cof.winning_next(s)
            if region != bdd.false:
                self.credit(out, region, s, goal)
                remaining &= ~region
        return remaining


def _add(out: Regions, target: Target, region: Node) -> None:
    out[target] = out[target] | region if target in out else region


class Decisions:
    """Hash-consed decision diagrams over the inputs: levels (input k, ENTERED) then
    (input k, NEW), for k in input order. A don't-care branch takes its first decided
    sibling, and a test whose branches agree is dropped (the `restrict` heuristic)."""

    def __init__(self, mission: Mission, cof: Cofactors) -> None:
        self.bdd = cof.bdd
        self.levels: list[tuple[int, int, list[dict[str, bool]]]] = []
        space = cof.space
        for k, inp in enumerate(mission.inputs):
            for when, p in ((ENTERED, ""), (NEW, "'")):
                var = space.inputs[k] + p
                cubes = [space.assignment({var: v}) for v in range(len(inp.domain))]
                self.levels.append((k, when, cubes))
        self.rows: dict[Test, Row] = {}
        self.row_list: list[Test] = []
        self._memo: dict[tuple[object, ...], Structure | None] = {}

    def build(self, regions: Regions, care: Node) -> Structure:
        """The decision diagram of a move on the `care` inputs (over the entered ones)."""
        parts = tuple(sorted(regions.items(), key=lambda kv: repr(kv[0])))
        out = self._mk(parts, care, 0)
        return NOT_ADMISSIBLE if out is None else out

    def _mk(self, parts: tuple[tuple[Target, Node], ...], care: Node, level: int
            ) -> Structure | None:
        bdd = self.bdd
        if care == bdd.false:
            return None
        key = (parts, care, level)
        if key in self._memo:
            return self._memo[key]
        live = tuple((t, u) for t, u in parts if u & care != bdd.false)
        if not live:
            raise InternalError("a move is undefined for some inputs")
        result: Structure
        if len(live) == 1:
            result = live[0][0]
        elif level == len(self.levels):
            raise InternalError("two moves for the same inputs")
        else:
            k, when, cubes = self.levels[level]
            children = [self._mk(tuple((t, bdd.let(c, u)) for t, u in live),
                                 bdd.let(c, care), level + 1) for c in cubes]
            decided = [c for c in children if c is not None]
            if all(c == decided[0] for c in decided):
                result = decided[0]
            else:
                test = (k, when, tuple(decided[0] if c is None else c for c in children))
                if test not in self.rows:
                    self.rows[test] = Row(len(self.row_list))
                    self.row_list.append(test)
                result = self.rows[test]
        self._memo[key] = result
        return result

    def test(self, row: Row) -> Test:
        return self.row_list[row.index]


def extract(mission: Mission, dfts: Dfts, clauses: Formulas, solved: Solved,
            starts: Sequence[Cell], progress: Callable[[int], None] | None = None) -> Strategy:
    """The strategy from the start cells (every start already known to be winning)."""
    cof = Cofactors(clauses, solved)
    moves = Moves(dfts, cof)
    f0 = mission.formation_names.index(mission.start.formation)
    start_regions: list[tuple[Cell, Regions]] = []
    for cell in sorted(starts):
        state = (f0, *cell)
        init = cof.next_inputs(cof.initial(state))
        regions: Regions = {}
        moves.credit(regions, init, state, 0)
        if init != cof.bdd.true:
            _add(regions, NOT_ADMISSIBLE, ~init)
        start_regions.append((cell, regions))
    entered = _reachable(moves, cof, [r for _, r in start_regions], progress)
    return _number(mission, moves, cof, entered, start_regions)


def _reachable(moves: Moves, cof: Cofactors, start_regions: list[Regions],
               progress: Callable[[int], None] | None) -> dict[NodeKey, Node]:
    """Every reachable node and the inputs it can be entered with (a worklist fixpoint)."""
    bdd = cof.bdd
    entered: dict[NodeKey, Node] = {}
    queue: deque[NodeKey] = deque()

    def reach(target: NodeKey, inputs: Node) -> None:
        old = entered.get(target, bdd.false)
        new = old | inputs
        if new != old:
            entered[target] = new
            if target not in queued:
                queued.add(target)
                queue.append(target)

    queued: set[NodeKey] = set()
    for regions in start_regions:
        for target, region in regions.items():
            if isinstance(target, tuple):
                reach(target, cof.entered(region, bdd.true))
    while queue:
        node = queue.popleft()
        queued.discard(node)
        if progress is not None:
            progress(len(entered))
        for target, region in moves.of(node).items():
            if isinstance(target, tuple):
                reach(target, cof.entered(region, entered[node]))
    return entered


def _number(mission: Mission, moves: Moves, cof: Cofactors, entered: dict[NodeKey, Node],
            start_regions: list[tuple[Cell, Regions]]) -> Strategy:
    """Decision diagrams on the reachable inputs; nodes numbered breadth-first."""
    decisions = Decisions(mission, cof)
    number: dict[NodeKey, int] = {}
    order: list[NodeKey] = []
    structures: list[Structure] = []

    def visit(structure: Structure) -> None:
        for target in _targets(decisions, structure):
            if target not in number:
                number[target] = len(order)
                order.append(target)

    start_structures = []
    for _, regions in start_regions:
        s = decisions.build(regions, cof.bdd.true)
        start_structures.append(s)
        visit(s)
    k = 0
    while k < len(order):
        node = order[k]
        s = decisions.build(moves.of(node), entered[node])
        structures.append(s)
        visit(s)
        k += 1
    refs = _References(decisions, number)
    start_refs = [refs.of(s) for s in start_structures]
    move_refs = [refs.of(s) for s in structures]
    names = mission.formation_names
    return Strategy(
        input_names=tuple(i.name for i in mission.inputs),
        input_domains=tuple(i.domain for i in mission.inputs),
        outputs=tuple(((c, r), names[f]) for (f, c, r), _ in order),
        goals=tuple(j for _, j in order),
        moves=tuple(move_refs),
        choices=tuple(refs.rows),
        starts=tuple((cell, ref) for (cell, _), ref in
                     zip(start_regions, start_refs, strict=True)),
    )


def _targets(decisions: Decisions, structure: Structure) -> list[NodeKey]:
    """Node targets of a structure, depth first, branches in value order."""
    out: list[NodeKey] = []
    seen: set[Structure] = set()
    stack = [structure]
    while stack:  # (no recursive closure: a cycle holding BDDs outlives its manager)
        s = stack.pop()
        if s in seen:
            continue
        seen.add(s)
        if isinstance(s, Row):
            stack.extend(reversed(decisions.test(s)[2]))
        elif isinstance(s, tuple):
            out.append(s)
    return out


class _References:
    """Final integer references: nodes by number, choices in the order first met."""

    def __init__(self, decisions: Decisions, number: dict[NodeKey, int]) -> None:
        self.decisions, self.number = decisions, number
        self.index: dict[Row, int] = {}
        self.rows: list[tuple[int, int, tuple[int, ...]]] = []

    def of(self, structure: Structure) -> int:
        if isinstance(structure, Row):
            if structure not in self.index:  # numbered before its children: pre-order
                self.index[structure] = len(self.rows)
                self.rows.append((0, 0, ()))
                k, when, children = self.decisions.test(structure)
                self.rows[self.index[structure]] = (k, when, tuple(self.of(c) for c in children))
            return choice_ref(self.index[structure])
        if isinstance(structure, tuple):
            return self.number[structure]
        return NOT_ADMISSIBLE
