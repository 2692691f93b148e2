"""Checks of the assumptions that need the game: assumptions the environment cannot keep
(E610: every run breaks one, so the liveness guarantees ask nothing) and assumptions the
swarm can force it to break (W711: the specification is not well-separated, Maoz and
Ringert's term).

Both are games without the liveness guarantees, built on the geometric DFTS: E610 asks
whether any run at all (both sides cooperating, the swarm moving as the DFTS lets it)
keeps every assumption from the start (`reasons.cooperative`); W711 solves the GR(1) game
whose only system goal is `false`, which the swarm wins exactly where it can force the
environment to violate a safety assumption or to miss a liveness assumption for ever.
Above `MAX_SEPARATION_STATES` states they are not run: building the game's relation alone
took 15 s on the 1024 x 1024 benchmark map, a quarter of synthesis there.
"""

from __future__ import annotations

from dataclasses import replace

from swarmspec.abstraction import reach
from swarmspec.abstraction.dfts import Dfts
from swarmspec.controller.program import StateKey
from swarmspec.diagnostics import Diagnostic, Note, error, warning
from swarmspec.limits import MAX_MINIMIZED, MAX_SEPARATION_STATES
from swarmspec.mission import ClauseKind, Mission
from swarmspec.synthesis.bdd import Node
from swarmspec.synthesis.bdd_game import Game, Space, dfts_relation, formulas
from swarmspec.synthesis.fixpoint import solve
from swarmspec.synthesis.reasons import assumption_core, start_has_play


def run(mission: Mission, dfts: Dfts) -> list[Diagnostic]:
    """E610 or W711 for a mission with assumptions and a start in the abstraction."""
    starts = [s for s in reach.start_keys(mission) if dfts.exists[s]]
    if not mission.assumptions or not starts or dfts.num_states > MAX_SEPARATION_STATES:
        return []
    space = Space(mission)
    rel, valid = dfts_relation(space, dfts)
    safety = [i for i, g in enumerate(mission.guarantees) if g.kind is ClauseKind.SAFETY]
    clauses = formulas(space, [])  # the environment's question alone: the swarm may move
    game = Game(mission, dfts, space, rel, valid & clauses.input_types, clauses)  # anyhow
    every = list(range(len(mission.assumptions)))
    small = len(every) <= MAX_MINIMIZED
    for start in starts:
        if not start_has_play(game, start):
            core = assumption_core(space, dfts, rel, valid, [], start) if small else every
            return [_cannot_keep(mission, core, start)]
    for start in starts:
        if _forced(space, dfts, rel, valid, safety, None, start):
            core = _forcing_core(space, dfts, rel, valid, safety, start) if small else every
            return [_not_separated(mission, core, start)]
    return []


def _forced(space: Space, dfts: Dfts, rel: Node, valid: Node, safety: list[int],
            assumptions: list[int] | None, start: StateKey) -> bool:
    """The swarm, within its safety guarantees, can force a violation of `assumptions`
    from `start`."""
    clauses = formulas(space, safety, None, assumptions)
    game = Game(space.mission, dfts, space, rel, valid & clauses.input_types,
                replace(clauses, sys_goals=[space.bdd.false]))
    return _won_from(game, solve(game).z, start)


def _forcing_core(space: Space, dfts: Dfts, rel: Node, valid: Node, safety: list[int],
                  start: StateKey) -> list[int]:
    """A minimal set of assumptions the swarm can still force the environment to break
    (deletion-based, like the cores of `core.py` and `reasons.py`)."""
    core = list(range(len(space.mission.assumptions)))
    for i in list(core):
        trial = [a for a in core if a != i]
        if trial and _forced(space, dfts, rel, valid, safety, trial, start):
            core = trial
    return core


def _won_from(game: Game, z: Node, start: StateKey) -> bool:
    """Every initial input the assumptions allow at `start` lies in `z`."""
    bdd, bits = game.bdd, game.space.state_bits(*start)
    init = bdd.let(bits, game.clauses.init_inputs & game.clauses.input_types)
    return bool(init != bdd.false and (init & ~bdd.let(bits, z)) == bdd.false)


def _where(mission: Mission, start: StateKey) -> str:
    f, c, r = start
    return f"({c},{r}) {mission.formation_names[f]}"


def _cannot_keep(mission: Mission, core: list[int], start: StateKey) -> Diagnostic:
    clauses = [mission.assumptions[i] for i in core] or list(mission.assumptions)
    first, rest = clauses[0], clauses[1:]
    declared = [f"'{i.name}'" for i in mission.inputs if i.initial is not None] \
        if any(c.kind is ClauseKind.INIT for c in clauses) else []
    return error(
        "E610", "the environment cannot keep its assumptions: from the start "
                f"{_where(mission, start)} no run meets "
                + ("this assumption" if not rest else
                   f"these {len(clauses)} assumptions together")
                + ", whatever the inputs and the swarm do",
        first.span,
        notes=[Note("together with this assumption", c.span) for c in rest]
              + ([Note(f"with the declared initial value of {', '.join(declared)}")]
                 if declared else [])
              + [Note("every run then breaks an assumption, so the liveness guarantees ask "
                      "nothing: any controller that keeps the safety guarantees 'meets' the "
                      "mission")],
        suggestion="weaken or remove one of them")


def _not_separated(mission: Mission, core: list[int], start: StateKey) -> Diagnostic:
    clauses = [mission.assumptions[i] for i in core]
    first, rest = clauses[0], clauses[1:]
    return warning(
        "W711", "the swarm can force the environment to break "
                + ("this assumption" if not rest else f"these {len(clauses)} assumptions")
                + f": from the start {_where(mission, start)}, by its moves alone (the "
                  "specification is not well-separated)", first.span,
        notes=[Note("together with this assumption", c.span) for c in rest]
              + [Note("a strategy may then 'win' by making the environment break an "
                      "assumption instead of meeting the guarantees")],
        suggestion="make every assumption one the environment can keep wherever the swarm "
                   "goes (e.g. not 'always (door -> next !open)' with 'always eventually "
                   "open': by waiting at the door the swarm keeps it shut)")
