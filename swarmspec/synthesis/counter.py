"""The environment's winning strategy (the GR(1) dual game), and concrete plays against it.

When the swarm loses from a start, the environment wins the dual game

    mu Z. OR_j nu Y. AND_i mu X. (!G_j | epre Z) & epre Y & (J_i | epre X)

(epre T: some next inputs the safety assumptions allow with which every move the swarm may
make lands in T): it keeps its assumptions and makes some liveness guarantee G_j hold only
finitely often, or leaves the swarm no move the safety guarantees allow. Its strategy is
read off the system's own fixpoint (`fixpoint.solve`), whose chaotic iteration narrows Z
goal by goal: a position removed when goal j narrowed z_s to z_s & Y_j has *rank* s, and

- where G_j holds, the environment picks next inputs from which every move leaves z_s
  (a lower rank, so this happens finitely often);
- elsewhere it keeps the play outside Y_j; with liveness assumptions it also visits them in
  turn, remembering which one it is after: the complements of the iterates of
  nu X. seed | cpre Y_j | (!J_i & cpre X), at the final Y_j, are its attractor layers toward
  assumption i (Koenighofer, Hofferek, Bloem: the counter-strategy of the dual formula).

The inputs stay symbolic: a choice is a BDD over the input bits, and the strategy takes the
current valuation when it is allowed, else the first one in the domains' order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from swarmspec.controller.program import StateKey, Valuation
from swarmspec.limits import PLAY_LIMIT
from swarmspec.mission import ClauseKind
from swarmspec.synthesis.bdd import Node
from swarmspec.synthesis.bdd_game import F, Game, Space, X, Y, cudd, input_var
from swarmspec.synthesis.extract import successors
from swarmspec.synthesis.fixpoint import Layers, Operators, Progress, solve
from swarmspec.synthesis.result import InternalError


@dataclass(frozen=True)
class Position:
    """A position of the game: the abstract state and the inputs it was entered with."""

    state: StateKey
    inputs: Valuation


@dataclass
class _Rank:
    """One narrowing of Z: z before it, the goal that narrowed it and its final Y layer."""

    z: Node
    goal: int
    y: Node
    seed: Node
    xs: list[list[Node]] | None = None
    """Per liveness assumption, the iterates of nu X at the final Y (computed on demand)."""


def pick(space: Space, u: Node, prefer: Valuation | None = None) -> Valuation:
    """A valuation in `u` (a BDD over the current input bits, not false): `prefer` if it is
    in `u`, else the first one in the order of the domains' product."""
    bdd = space.bdd
    if prefer is not None and (not prefer or bdd.let(valuation_bits(space, prefer), u)
                               == bdd.true):
        return prefer
    values = []
    for k, inp in enumerate(space.mission.inputs):
        for v in range(len(inp.domain)):
            part = bdd.let(space.assignment({space.inputs[k]: v}), u)
            if part != bdd.false:
                values.append(v)
                u = part
                break
    return tuple(values)


def valuation_bits(space: Space, valuation: Valuation, primed: bool = False
                   ) -> dict[str, bool]:
    p = "'" if primed else ""
    return space.assignment({input_var(k) + p: v for k, v in enumerate(valuation)})


class CounterStrategy:
    """The environment's winning strategy on a solved game (see the module docstring)."""

    def __init__(self, game: Game, progress: Progress | None = None) -> None:
        self.game, self.space, self.bdd = game, game.space, game.bdd
        self.ops = Operators(game)
        self._dd = cudd()
        self._ranks: list[_Rank] = []
        self.solution = solve(game, progress, self._narrowed)
        self.z = self.solution.z
        self._to_current = {b + "'": b for b in self.space.all_bits(self.space.inputs)}

    def _narrowed(self, z: Node, goal: int, layers: Layers) -> None:
        self._ranks.append(_Rank(z, goal, layers.final, layers.seed))

    def bits(self, pos: Position) -> dict[str, bool]:
        f, c, r = pos.state
        return {**self.space.state_bits(f, c, r), **valuation_bits(self.space, pos.inputs)}

    def _holds(self, u: Node, bits: dict[str, bool]) -> bool:
        return bool(self.bdd.let(bits, u) == self.bdd.true)

    def rank(self, pos: Position) -> int | None:
        """The narrowing step that removed `pos` from Z (None: the swarm wins from it)."""
        bits = self.bits(pos)
        for s, rank in enumerate(self._ranks):
            if self._holds(rank.z, bits) and not self._holds(rank.y, bits):
                return s
        return None

    def denied(self, pos: Position) -> int:
        """The liveness guarantee (index into the game's goals) denied from `pos`."""
        s = self.rank(pos)
        if s is None:
            raise InternalError(f"position {pos} is winning for the swarm")
        return self._ranks[s].goal

    def losing_inputs(self, state: StateKey) -> Node:
        """The initial inputs with which the swarm loses at a start state."""
        init = self.bdd.let(self.space.state_bits(*state), self.game.clauses.init_inputs)
        return init & ~self.solution.winning(state)

    def _iterates(self, rank: _Rank) -> list[list[Node]]:
        if rank.xs is None:
            ops = self.ops
            unless = rank.seed | ops.cpre(rank.y)
            rank.xs = []
            for goal in self.game.clauses.env_goals:
                x, its = ops.valid, [ops.valid]
                while (nx := unless | (~goal & ops.cpre(x))) != x:
                    x = nx
                    its.append(x)
                rank.xs.append(its)
        return rank.xs

    def target(self, pos: Position, memory: int) -> tuple[Node, int]:
        """The positions the environment forces the next one into, and its new memory."""
        s = self.rank(pos)
        if s is None:
            raise InternalError(f"position {pos} is winning for the swarm")
        rank, bits = self._ranks[s], self.bits(pos)
        clauses = self.game.clauses
        if self._holds(clauses.sys_goals[rank.goal], bits):
            return ~rank.z, memory
        if not clauses.env_goals:
            return ~rank.y, memory
        i = memory % len(clauses.env_goals)
        if self._holds(clauses.env_goals[i], bits):
            return ~rank.y, (i + 1) % len(clauses.env_goals)
        its = self._iterates(rank)[i]
        r = next((r for r, x in enumerate(its) if not self._holds(x, bits)), None)
        if not r:
            raise InternalError(f"position {pos} is outside the environment's attractor")
        return ~its[r - 1], i

    def choices(self, pos: Position, target: Node) -> Node:
        """The next inputs (as current input bits) the safety assumptions allow at `pos` with
        which every move the swarm may make lands in `target`."""
        bits = self.bits(pos)
        moves = self.bdd.let(bits, self.ops.sys)
        escape = self._dd.and_exists(moves, self.ops.prime(~target), self.ops.next_state)
        ok = self.bdd.let(bits, self.ops.env) & ~escape
        return self.bdd.let(self._to_current, ok) if self._to_current else ok

    def respond(self, pos: Position, memory: int) -> tuple[Valuation, int]:
        """The environment's next inputs at `pos`, and its new memory."""
        target, memory = self.target(pos, memory)
        ok = self.choices(pos, target)
        if ok == self.bdd.false:
            raise InternalError(f"the environment has no winning inputs at {pos}")
        return pick(self.space, ok, pos.inputs), memory

    def stuck(self, pos: Position) -> bool:
        """Whatever admissible inputs come next, the swarm has no legal move from `pos`."""
        bits = self.bits(pos)
        env = self.bdd.let(bits, self.ops.env)
        some_move = self.bdd.exist(self.ops.next_state, self.bdd.let(bits, self.ops.sys))
        return bool(env != self.bdd.false and env & some_move == self.bdd.false)

    def moves(self, pos: Position, inputs: Valuation) -> list[StateKey]:
        """The swarm's moves from `pos` that the DFTS and the safety guarantees allow once
        the environment has picked `inputs`, in the strategy's tie order."""
        bits = {**self.bits(pos), **valuation_bits(self.space, inputs, primed=True)}
        rel = self.bdd.let(bits, self.ops.sys)
        return [s for s in successors(self.game.dfts, pos.state)
                if self._holds(rel, self.space.state_bits(*s, True))]


@dataclass(frozen=True)
class Doom:
    """A position from which the environment can leave the swarm without a move the safety
    guarantees allow (the swarm's safety game is lost there)."""

    turns: int
    """Within this many of its inputs at most."""
    guarantees: tuple[int, ...]
    """Indices into mission.guarantees: the safety guarantees each of which alone loses it,
    or, when none does alone, all the game's safety guarantees (empty: the DFTS alone)."""


class SafetyRegion:
    """Where the swarm can keep the game's safety guarantees forever, whatever admissible
    inputs come: gfp Z. cpre Z, whose iterates Z_0 = valid, Z_k+1 = Z_k & cpre Z_k say
    within how many inputs the environment can block the swarm from outside it."""

    def __init__(self, game: Game) -> None:
        self.game, self.ops = game, Operators(game)
        self._layers: dict[int | None, list[Node]] = {}

    def _iterates(self, guarantee: int | None) -> list[Node]:
        """Z_0, Z_1, ... up to the fixpoint, with every safety guarantee of the game (None)
        or the one `guarantee` alone."""
        if guarantee not in self._layers:
            ops, game = self.ops, self.game
            body = game.clauses.compiler.compile(game.mission.guarantees[guarantee].body) \
                if guarantee is not None else game.clauses.sys_safety
            moves = game.dfts_rel & body
            layers = [ops.valid]
            while True:
                into = ops.dd.and_exists(moves, ops.prime(layers[-1]), ops.next_state)
                z = layers[-1] & ops.dd.or_forall(ops.not_env, into, ops.next_inputs)
                if z == layers[-1]:
                    break
                layers.append(z)
            self._layers[guarantee] = layers
        return self._layers[guarantee]

    def _lost(self, guarantee: int | None, bits: dict[str, bool]) -> int | None:
        """The first iterate that leaves the position out (None: it is safe)."""
        t = self.game.bdd.true
        return next((k for k, z in enumerate(self._iterates(guarantee))
                     if self.game.bdd.let(bits, z) != t), None)

    def safety_guarantees(self) -> list[int]:
        mission = self.game.mission
        return [i for i in self.game.clauses.chosen
                if mission.guarantees[i].kind is ClauseKind.SAFETY]

    def doom(self, pos: Position) -> Doom | None:
        """None if the swarm can keep its safety guarantees forever from `pos`."""
        space = self.game.space
        bits = {**space.state_bits(*pos.state), **valuation_bits(space, pos.inputs)}
        turns = self._lost(None, bits)
        if turns is None:
            return None
        clauses = self.safety_guarantees()
        alone = tuple(i for i in clauses if self._lost(i, bits) is not None)
        return Doom(turns, alone or tuple(clauses))


Policy = Callable[[Position, Valuation, list[StateKey]], StateKey]
"""The swarm's choice among its legal moves, once the environment has picked its inputs."""


@dataclass(frozen=True)
class Play:
    """A play of the counter-strategy against a swarm policy: `positions[loop:]` repeats
    forever (back to `positions[loop]`), or, when `loop` is None, the environment then
    picks `blocked` and the swarm has no legal move."""

    positions: tuple[Position, ...]
    loop: int | None
    blocked: Valuation | None = None
    denied: int | None = None
    """The liveness guarantee (index into the game's goals) the loop never meets."""


def unroll(counter: CounterStrategy, start: Position, policy: Policy) -> Play:
    """The play from `start` (a losing position) until it closes a loop or blocks the swarm."""
    positions: list[Position] = []
    seen: dict[tuple[Position, int], int] = {}
    pos, memory = start, 0
    while (pos, memory) not in seen:
        if len(positions) >= PLAY_LIMIT:
            raise InternalError(f"the counter-play did not close a loop in {PLAY_LIMIT} steps")
        seen[pos, memory] = len(positions)
        positions.append(pos)
        inputs, memory = counter.respond(pos, memory)
        moves = counter.moves(pos, inputs)
        if not moves:
            return Play(tuple(positions), None, inputs)
        pos = Position(policy(pos, inputs, moves), inputs)
    loop = seen[pos, memory]
    return Play(tuple(positions), loop, None, counter.denied(positions[loop]))


class Toward:
    """The swarm's moves in `explain`'s play: toward the states where the denied goal can
    hold, fewest DFTS steps first; where none can be reached, toward its cells in any
    formation; ties in the strategy's order (so it stays when nothing gets closer)."""

    def __init__(self, counter: CounterStrategy) -> None:
        self.counter = counter
        self._layers: dict[tuple[int, bool], list[Node]] = {}

    def _distances(self, goal: int, cells: bool) -> list[Node]:
        """Backward BFS layers over the DFTS (inputs and safety ignored) from the goal's
        states, or, with `cells`, from every existing state in a cell of the goal."""
        key = (goal, cells)
        if key not in self._layers:
            c = self.counter
            sp, game, bdd = c.space, c.game, c.bdd
            state = sp.all_bits([F, X, Y])
            hidden = sp.all_bits(sp.inputs) + (sp.all_bits([F]) if cells else [])
            layer = bdd.exist(hidden, game.clauses.sys_goals[goal]) & \
                bdd.exist(sp.all_bits(sp.inputs), game.valid)
            prime = {b: b + "'" for b in state}
            layers = [layer]
            while (nxt := layer | c._dd.and_exists(game.dfts_rel, bdd.let(prime, layer),
                                                   [b + "'" for b in state])) != layer:
                layer = nxt
                layers.append(layer)
            self._layers[key] = layers
        return self._layers[key]

    def distance(self, goal: int, state: StateKey, cells: bool = False) -> int:
        bits = self.counter.space.state_bits(*state)
        layers = self._distances(goal, cells)
        t = self.counter.bdd.true
        return next((k for k, u in enumerate(layers) if self.counter.bdd.let(bits, u) == t),
                    len(layers) + 1)

    def __call__(self, pos: Position, inputs: Valuation, moves: list[StateKey]) -> StateKey:
        goal = self.counter.denied(pos)
        return min(moves, key=lambda s: (self.counter.stuck(Position(s, inputs)),
                                         self.distance(goal, s),
                                         self.distance(goal, s, cells=True)))
