"""The GR(1) fixpoint on the symbolic game (dd.cudd), with the layers strategy extraction reads.

    Z = gfp Z. AND_j Y_j,   Y_j = lfp Y. OR_i gfp X. (G_j & cpre Z) | cpre Y | (!J_i & cpre X)

over positions (state, inputs); `cpre T` holds where, for every next input
valuation the safety assumptions allow, the system has a move (DFTS edge,
safety guarantees) into T. The inputs stay symbolic throughout.

What makes it fast on grid maps, where the attractors are long (about the
path length, 2N layers on an N x N map) and each layer differs from the last
only along a thin front:

- without liveness assumptions each Y_j is an attractor computed from its
  frontier: a position can enter layer r+1 only if some admissible move leads
  into the newest layer, so `cpre` is evaluated on those candidates only;
- Y_j depends on Z only through its seed G_j & cpre Z: Z is narrowed right
  after each goal (Z := Z & Y_j), so the next goals' seeds already leave out
  what the earlier ones lost, and when a round leaves a seed unchanged its
  layers are reused as they are (usually the whole last round);
- an attractor stops as soon as it covers Z: later layers hold only
  positions outside Z, which the outer intersection drops anyway.

The layers are kept (CUDD shares almost all nodes between consecutive
layers), and `Solution.ranks` reads a state's rank per input valuation by
binary search over them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from swarmspec.synthesis.bdd import Manager, Node
from swarmspec.synthesis.bdd_game import F, Game, X, Y, cudd

Progress = Callable[[str, str], None]
"""progress(stage, detail): called as a long stage advances."""


@dataclass
class Layers:
    """The layers of one Y_j: ys[r] is Y_j^r (nested), xs[r][i] the X set of assumption i
    computed in round r (empty without liveness assumptions)."""

    seed: Node
    ys: list[Node]
    xs: list[list[Node]] = field(default_factory=list)

    @property
    def final(self) -> Node:
        return self.ys[-1]


class Operators:
    """cpre, priming and the attractors over one game."""

    def __init__(self, game: Game) -> None:
        sp = game.space
        self.bdd = sp.bdd
        self.dd = cudd()
        state = sp.all_bits([F, X, Y])
        inputs = sp.all_bits(sp.inputs)
        self.prime_map = {b: b + "'" for b in state + inputs}
        self.next_state = [b + "'" for b in state]
        self.next_inputs = [b + "'" for b in inputs]
        self.valid = game.valid
        self.sys = game.dfts_rel & game.clauses.sys_safety
        self.env = game.clauses.env_safety
        self.not_env = ~self.env

    def prime(self, u: Node) -> Node:
        return self.bdd.let(self.prime_map, u)

    def cpre(self, y: Node, y_next: Node | None = None, sources: Node | None = None) -> Node:
        """Positions (among `sources`, default all) that can force a move into `y`."""
        moves = self.sys if sources is None else self.sys & sources
        target = self.prime(y) if y_next is None else y_next
        good = self.dd.and_exists(moves, target, self.next_state)
        return self.dd.or_forall(self.not_env, good, self.next_inputs) & self.valid

    def some_move_into(self, front_next: Node) -> Node:
        """Positions with some admissible move into the (primed) set."""
        into = self.dd.and_exists(self.sys, front_next, self.next_state)
        return self.dd.and_exists(self.env, into, self.next_inputs)

    def attractor(self, seed: Node, cover: Node, report: Callable[[int], None]) -> Layers:
        """Layers of lfp Y. seed | cpre Y, frontier by frontier, until Y covers `cover`."""
        bdd = self.bdd
        y = (seed | self.cpre(bdd.false)) & self.valid
        layers = Layers(seed, [y])
        front, y_next = y, self.prime(y)
        while cover & ~y != bdd.false:
            report(len(layers.ys))
            candidates = self.some_move_into(self.prime(front)) & ~y
            if candidates == bdd.false:
                break
            front = candidates & self.cpre(y, y_next, candidates)
            if front == bdd.false:
                break
            y |= front
            y_next |= self.prime(front)
            layers.ys.append(y)
        return layers

    def layers(self, seed: Node, env_goals: list[Node], cover: Node,
               report: Callable[[int], None]) -> Layers:
        """Layers of lfp Y. OR_i gfp X. seed | cpre Y | (!J_i & cpre X), until Y covers
        `cover`; the X sets of each round are kept for extraction."""
        bdd = self.bdd
        y = bdd.false
        layers = Layers(seed, [])
        while cover & ~y != bdd.false:
            report(len(layers.ys))
            unless = seed | self.cpre(y)
            new_y, xs = y, []
            for goal in env_goals:
                x = self.valid
                while True:
                    nx = unless | (~goal & self.cpre(x))
                    if nx == x:
                        break
                    x = nx
                xs.append(x)
                new_y |= x
            if new_y == y:
                break
            y = new_y
            layers.ys.append(y)
            layers.xs.append(xs)
        if not layers.ys:
            layers.ys.append(bdd.false)
            layers.xs.append([bdd.false for _ in env_goals])
        return layers


@dataclass
class Solution:
    """The winning positions and, per liveness guarantee, its layers at the fixpoint."""

    game: Game
    z: Node
    per_goal: list[Layers]
    rounds: int
    """Rounds over the goals until Z stopped narrowing."""

    def __post_init__(self) -> None:
        self._hint: dict[tuple[int, int], int] = {}
        """(goal, class number) -> the last rank found: the search starts there."""

    def winning(self, state: tuple[int, int, int]) -> Node:
        """Winning inputs at a state (formation index, column, row)."""
        return self.game.bdd.let(self.game.space.state_bits(*state), self.z)

    def ranks(self, goal: int, key: tuple[int, int, int]) -> list[tuple[int, int, Node]]:
        """(rank, X mask, inputs) classes of the positions at a state in Y_goal: the first
        layer holding them and the liveness assumptions whose X set of that round does."""
        bdd = self.game.bdd
        state = self.game.space.state_bits(*key)
        layers = self.per_goal[goal]
        ys = layers.ys
        out: list[tuple[int, int, Node]] = []
        covered, lo = bdd.false, 0
        full = bdd.let(state, ys[-1])
        while covered != full:
            r = self._first_change((goal, len(out)), state, lo, covered)
            here = bdd.let(state, ys[r])
            for mask, part in _x_classes(bdd, layers, r, state, here & ~covered):
                out.append((r, mask, part))
            covered, lo = here, r + 1
        return out

    def _first_change(self, hint: tuple[int, int], state: dict[str, bool], lo: int,
                      covered: Node) -> int:
        """The first layer from `lo` on that adds inputs at `state` (there is one; layers are
        nested, so the test is monotone): a galloping search from the last answer, since
        extraction asks about neighbouring states one after another and their ranks differ
        by about one."""
        ys = self.per_goal[hint[0]].ys
        bdd = self.game.bdd

        def changed(r: int) -> bool:
            return bool(bdd.let(state, ys[r]) != covered)

        last = len(ys) - 1  # changed(last) holds: the caller checked it
        start = min(max(lo, self._hint.get(hint, lo)), last)
        step = 1
        if changed(start):  # the answer is in (low, high]
            low, high = lo - 1, start
            while high - step >= lo and changed(high - step):
                high -= step
                step *= 2
            low = max(low, high - step)
        else:
            low, high = start, last
            while low + step < last and not changed(low + step):
                low += step
                step *= 2
            high = min(last, low + step)
        while high - low > 1:
            mid = (low + high) // 2
            if changed(mid):
                high = mid
            else:
                low = mid
        self._hint[hint] = high
        return high


def _x_classes(bdd: Manager, layers: Layers, r: int, state: dict[str, bool], inputs: Node
               ) -> list[tuple[int, Node]]:
    """Split `inputs` by which X sets of round r hold them (bit i: assumption i)."""
    parts = [(0, inputs)]
    for i, x in enumerate(layers.xs[r] if layers.xs else []):
        xi = bdd.let(state, x)
        split = []
        for mask, part in parts:
            for m, p in ((mask | (1 << i), part & xi), (mask, part & ~xi)):
                if p != bdd.false:
                    split.append((m, p))
        parts = split
    return parts


def _reporter(progress: Progress | None, where: str) -> Callable[[int], None]:
    def report(layer: int) -> None:
        if progress is not None:
            progress("fixpoint", f"{where}, layer {layer}")
    return report


Narrowed = Callable[[Node, int, Layers], None]
"""narrowed(z, j, layers): goal j's layers (computed to their fixpoint) removed positions
from z; what the environment's counter-strategy reads (`counter.py`)."""


def solve(game: Game, progress: Progress | None = None,
          narrowed: Narrowed | None = None) -> Solution:
    """Z and the layers of every Y_j at the fixpoint.

    Z is narrowed after each goal (Z := Z & Y_j, a chaotic iteration of the same monotone
    operator, so it reaches the same greatest fixpoint), which lets the next goal's seed
    see the positions already known to be lost; rounds repeat until one leaves Z as it
    was, so every kept layer belongs to the final Z's seed."""
    ops = Operators(game)
    goals = game.clauses.sys_goals
    z = ops.valid
    cz = ops.cpre(z)
    per_goal: list[Layers | None] = [None] * len(goals)
    rounds = 0
    while True:
        rounds += 1
        changed = False
        for j, goal in enumerate(goals):
            seed = goal & cz
            layers = per_goal[j]
            if layers is None or layers.seed != seed:
                report = _reporter(progress, f"round {rounds}, goal {j + 1} of {len(goals)}")
                if game.clauses.env_goals:
                    layers = ops.layers(seed, game.clauses.env_goals, z, report)
                else:
                    layers = ops.attractor(seed, z, report)
                per_goal[j] = layers
            new_z = z & layers.final
            if new_z != z:
                if narrowed is not None:
                    narrowed(z, j, layers)
                z, cz, changed = new_z, ops.cpre(new_z), True
        if not changed:
            return Solution(game, z, [y for y in per_goal if y is not None], rounds)
