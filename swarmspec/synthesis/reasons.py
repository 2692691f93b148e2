"""Why an unrealizable mission fails, as one reason class, with the clauses that matter and a
counter-play.

The classes, decided in this order on the core (the minimal unrealizable set of guarantees
of `core.py`):

- "initial": the start is lost before the first move (a start state missing from the
  abstraction, an initial guarantee false there, or no move the safety guarantees allow);
- "unreachable-walls" / "-only" / "-pruned" / "-formation": a liveness guarantee of the core
  holds in no state the start can reach (`abstraction.reach` names the cause);
- "conflicting-guarantees": no play at all meets the core, even with an environment that
  helps and ignores its assumptions (a cooperative game);
- "conflicting-assumptions": some play meets the core, but none that also keeps the
  assumptions: by merely keeping them the environment wins (the minimal set of
  assumptions for which that holds is the assumption core);
- "counter-play": the environment could let the swarm win but has a strategy that beats it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from swarmspec import formula
from swarmspec.abstraction import reach
from swarmspec.abstraction.dfts import Dfts
from swarmspec.controller.program import Edge, StateKey
from swarmspec.diagnostics import Span
from swarmspec.mission import Cell, Clause, ClauseKind, Mission
from swarmspec.synthesis.bdd import Node
from swarmspec.synthesis.bdd_game import Formulas, Game, Space, formulas
from swarmspec.synthesis.counter import CounterStrategy, Play, Position, Toward, pick, unroll
from swarmspec.synthesis.fixpoint import Operators, Progress
from swarmspec.synthesis.result import Explanation

CLASSES = {
    "initial": "initial state losing",
    "unreachable-walls": "unreachable (walls)",
    "unreachable-only": "unreachable (only rules)",
    "unreachable-pruned": "unreachable (pruned moves)",
    "unreachable-formation": "unreachable (formation does not fit)",
    "conflicting-guarantees": "conflicting guarantees",
    "conflicting-assumptions": "conflicting assumptions",
    "counter-play": "environment counter-play",
}
"""Reason class -> how it is named in one line."""


@dataclass(frozen=True)
class Reason:
    """The reason class of an unrealizable mission, with what is involved."""

    kind: str
    message: str
    cells: tuple[Cell, ...] = ()
    formations: tuple[str, ...] = ()
    spans: tuple[Span, ...] = ()
    """Source lines involved besides the core (only rules, assumptions)."""

    @property
    def title(self) -> str:
        return CLASSES[self.kind]

    @property
    def line(self) -> str:
        """The one-line summary: class first."""
        return f"{self.title}: {self.message}"


@dataclass(frozen=True)
class Diagnosis:
    """Everything `swarmspec explain` says about an unrealizable mission."""

    reason: Reason
    guarantees: tuple[Clause, ...]
    """The minimal unrealizable set of guarantees."""
    assumptions: tuple[Clause, ...]
    """The assumptions that matter (see `assumption_core` and `respected`)."""
    assumptions_role: str
    """"conflict": together they make the core impossible; "respected": they restricted the
    environment along the counter-play; "": none matter."""
    play: Play | None
    game: Game | None = None
    unreachable: reach.Unreachable | None = None
    counter: CounterStrategy | None = None
    """The environment's strategy (on the core's game), for `swarmspec play`."""


def cooperative(game: Game) -> Node:
    """Positions from which some play (both sides choosing) keeps every safety clause and
    meets every liveness clause of both sides infinitely often (a generalised Buechi game
    with existential moves)."""
    ops = Operators(game)
    dd = ops.dd

    def epre(t: Node) -> Node:
        into = dd.and_exists(ops.sys, ops.prime(t), ops.next_state)
        return dd.and_exists(ops.env, into, ops.next_inputs) & ops.valid

    clauses = game.clauses
    goals = [*clauses.sys_goals, *clauses.env_goals]
    z = ops.valid
    while True:
        new_z = z
        for goal in goals:
            y = goal & epre(z)
            while (ny := y | epre(y)) != y:
                y = ny
            new_z &= y
        if new_z == z:
            return z
        z = new_z


def start_has_play(game: Game, start: StateKey) -> bool:
    space = game.space
    init = space.bdd.let(space.state_bits(*start), game.clauses.init_inputs)
    return bool(init & space.bdd.let(space.state_bits(*start), cooperative(game))
                != space.bdd.false)


def _game(space: Space, dfts: Dfts, rel: Node, valid: Node, chosen: Sequence[int],
          assumptions: Sequence[int] | None) -> Game:
    clauses: Formulas = formulas(space, chosen, None, assumptions)
    return Game(space.mission, dfts, space, rel, valid & clauses.input_types, clauses)


def assumption_core(space: Space, dfts: Dfts, rel: Node, valid: Node, chosen: Sequence[int],
                    start: StateKey) -> list[int]:
    """A minimal set of assumptions (indices) with which no play meets the guarantees
    `chosen` from `start` (deletion-based, like the guarantee core)."""
    core = list(range(len(space.mission.assumptions)))
    for i in list(core):
        trial = [a for a in core if a != i]
        if not start_has_play(_game(space, dfts, rel, valid, chosen, trial), start):
            core = trial
    return core


def respected(counter: CounterStrategy, play: Play) -> list[int]:
    """The assumptions that restricted the environment's choices along the play: a safety
    assumption that rules out some next inputs at a position of the play, an initial one
    that rules out some initial inputs, and every liveness assumption (the loop meets it)."""
    space, bdd = counter.space, counter.bdd
    clauses = counter.game.clauses
    prime = {b: b + "'" for b in space.all_bits(space.inputs)}
    types_next = bdd.let(prime, clauses.input_types) if prime else bdd.true
    out = []
    for i, clause in enumerate(space.mission.assumptions):
        body = clauses.compiler.compile(clause.body)
        if clause.kind is ClauseKind.LIVENESS:
            binding = True
        elif clause.kind is ClauseKind.INIT:
            binding = (clauses.input_types & ~body) != bdd.false
        else:
            binding = any((types_next & ~bdd.let(counter.bits(pos), body)) != bdd.false
                          for pos in play.positions)
        if binding:
            out.append(i)
    return out


def losing_start(counter: CounterStrategy, starts: Sequence[StateKey]
                 ) -> Position | None:
    for state in starts:
        lost = counter.losing_inputs(state)
        if lost != counter.bdd.false:
            return Position(state, pick(counter.space, lost))
    return None


def diagnose(mission: Mission, geometric: Dfts, dfts: Dfts, pruned: Sequence[Edge],
             why: Explanation, progress: Progress | None = None) -> Diagnosis:
    """The reason class, cores and counter-play of an unrealizable mission (`why` is
    synthesis's explanation, with the guarantee core)."""
    core = tuple(why.core)
    if why.kind in ("start-missing", "init-guarantee"):
        return Diagnosis(Reason("initial", why.message), core, (), "", None)
    from swarmspec.synthesis.bdd_game import Space, dfts_relation

    space = Space(mission)
    rel, valid = dfts_relation(space, dfts)
    chosen = [mission.guarantees.index(c) for c in core]
    game = _game(space, dfts, rel, valid, chosen, None)
    counter = CounterStrategy(game, progress)
    start = losing_start(counter, reach.start_keys(mission))
    if start is None:  # the core is lost from a start: synthesis said so
        raise ValueError("the core's game is won from every start")
    play = unroll(counter, start, Toward(counter))
    reason, unreachable = _classify(mission, geometric, dfts, pruned, core, counter, start)
    if reason.kind == "conflicting-assumptions":
        idx = assumption_core(space, dfts, rel, valid, chosen, start.state)
        role = "conflict"
    else:
        idx, role = respected(counter, play), "respected"
    assumptions = tuple(mission.assumptions[i] for i in idx)
    if reason.kind == "conflicting-assumptions":
        reason = Reason(reason.kind, reason.message, spans=tuple(a.span for a in assumptions))
    return Diagnosis(reason, core, assumptions, role if assumptions else "", play, game,
                     unreachable, counter)


def _classify(mission: Mission, geometric: Dfts, dfts: Dfts, pruned: Sequence[Edge],
              core: tuple[Clause, ...], counter: CounterStrategy, start: Position
              ) -> tuple[Reason, reach.Unreachable | None]:
    space, game = counter.space, counter.game
    where = _state_text(mission, start.state)
    if counter.stuck(start):
        broken = false_at(counter, core, start)
        if broken is not None:
            return _broken_at_start(mission, where, broken, counter, start), None
        return Reason("initial", f"at the start {where} the swarm has no move the safety "
                                 "guarantees allow"), None
    for clause in core:
        if clause.kind is ClauseKind.LIVENESS:
            found = reach.diagnose(mission, geometric, dfts, pruned, clause)
            if found is not None:
                return Reason(f"unreachable-{found.cause}", found.message, found.cells,
                              found.formations, tuple(r.span for r in found.rules)), found
    chosen = list(game.clauses.chosen)
    bare = _game(space, game.dfts, game.dfts_rel, counter.ops.valid, chosen, [])
    if not start_has_play(bare, start.state):
        return Reason("conflicting-guarantees",
                      f"no run from {where} meets these guarantees together, whatever the "
                      "inputs do"), None
    if not start_has_play(game, start.state):
        return Reason("conflicting-assumptions",
                      f"some runs from {where} meet the guarantees, but none that keeps the "
                      "assumptions: by keeping them the environment wins"), None
    denied = [c for c in core if c.kind is ClauseKind.LIVENESS][counter.denied(start)] \
        if any(c.kind is ClauseKind.LIVENESS for c in core) else None
    what = f"'{denied.text}'" if denied else "the safety guarantees"
    return Reason("counter-play", f"from {where} the environment can keep its assumptions and "
                                  f"still deny {what}"), None


def false_at(counter: CounterStrategy, core: Sequence[Clause], pos: Position
             ) -> Clause | None:
    """The first safety guarantee of `core` that is false at `pos` whatever comes next (a
    safety guarantee holds at every step, the first one included)."""
    compiler, bits = counter.game.clauses.compiler, counter.bits(pos)
    for clause in core:
        if clause.kind is ClauseKind.SAFETY and \
                counter.bdd.let(bits, compiler.compile(clause.body)) == counter.bdd.false:
            return clause
    return None


def valuation_text(counter: CounterStrategy, clause: Clause, pos: Position) -> str:
    """The value of each atom of `clause` at `pos` (the ones under `next` excluded: they
    are about the step after), e.g. 'home = true, column = false'."""
    compiler, bits = counter.game.clauses.compiler, counter.bits(pos)
    nexts = {id(a) for n in formula.walk(clause.body) if isinstance(n, formula.Next)
             for a in formula.atoms(n.operand)}
    values: dict[str, bool] = {}
    for atom in formula.atoms(clause.body):
        if id(atom) not in nexts:
            text = formula.to_text(atom)
            values.setdefault(text, counter.bdd.let(bits, compiler.compile(atom))
                              == counter.bdd.true)
    return ", ".join(f"{name} = {str(v).lower()}" for name, v in values.items())


def _broken_at_start(mission: Mission, where: str, clause: Clause, counter: CounterStrategy,
                     start: Position) -> Reason:
    s = clause.span
    inputs = ", ".join(f"{i.name} = {str(i.domain[v]).lower()}"
                       for i, v in zip(mission.inputs, start.inputs, strict=True))
    values = valuation_text(counter, clause, start)
    return Reason("initial", f"at the start {where}{f' with {inputs}' if inputs else ''} the "
                             f"safety guarantee '{' '.join(clause.text.split())}' "
                             f"(line {s.line}) is already false"
                             f"{f': {values}' if values else ''}; it holds at every step, the "
                             "first one included: start elsewhere or in another formation, or "
                             "weaken the guarantee", spans=(s,))


def _state_text(mission: Mission, state: StateKey) -> str:
    f, c, r = state
    return f"({c},{r}) {mission.formation_names[f]}"
