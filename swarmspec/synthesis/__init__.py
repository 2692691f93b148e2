"""Synthesis: from a mission and its abstraction to an explicit strategy (or an explanation).

Back ends (`BACKENDS`): "bdd" (the default) solves the GR(1) game as BDDs
in CUDD with swarmspec's own fixpoint (`bdd_game.py`, `fixpoint.py`; inputs
stay symbolic); below `EXPLICIT_LIMIT` it cross-checks the winning set
against the explicit game, above it the BDD path alone decides. "explicit"
uses the numpy game alone (`explicit.py`, which lists every input valuation);
"omega" solves an independently built game with omega's own GR(1) solver
(`omega_backend.py`, realizability and a symbolic transducer); "tulip" runs
TuLiP as a reference (`tulip_backend.py`, realizability only).
An unknown back end is refused before any work. The strategy is extracted
from either engine's layers (`extract.py`); an unrealizable mission gets an
explanation with a minimal core (`core.py`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from swarmspec.abstraction.dfts import Dfts
from swarmspec.limits import EXPLICIT_LIMIT as EXPLICIT_LIMIT
from swarmspec.limits import EXPLICIT_MAX as EXPLICIT_MAX
from swarmspec.mission import ClauseKind, Mission
from swarmspec.synthesis import bdd_game
from swarmspec.synthesis.core import Start, explain, losing, start_states, start_text
from swarmspec.synthesis.extract import Solved, extract
from swarmspec.synthesis.fixpoint import Progress, Solution
from swarmspec.synthesis.result import (
    AbstractionStats,
    Explanation,
    GameStats,
    GameTooLarge,
    InternalError,
    OmegaStats,
    SynthesisResult,
    TulipStats,
)
from swarmspec.synthesis.strategy import Strategy

if TYPE_CHECKING:  # the QP feasibility stage (casadi) is imported where it runs
    from swarmspec.abstraction.feasibility import Abstraction
    from swarmspec.synthesis.explicit import ExplicitSolution

__all__ = ["BACKENDS", "EXPLICIT_LIMIT", "EXPLICIT_MAX", "AbstractionStats", "Explanation",
           "GameStats", "GameTooLarge", "InternalError", "OmegaStats", "Progress",
           "SynthesisResult", "TulipStats", "UnknownBackend", "check_backend", "synthesize"]



def explicit_size(mission: Mission, dfts: Dfts) -> int:
    """DFTS states x input valuations^2: what the explicit game enumerates."""
    valuations = math.prod(len(i.domain) for i in mission.inputs)
    return dfts.num_states * valuations * valuations


class Stopwatch:
    """Per-stage wall times, in the order the stages ran."""

    def __init__(self, timings: dict[str, float] | None = None) -> None:
        self.timings: dict[str, float] = dict(timings or {})
        self._t = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.timings[stage] = round(now - self._t, 4)
        self._t = now


class Results(Protocol):
    """Makes a run's result from its verdict and its strategy or explanation."""

    def __call__(self, ok: bool, strategy: Strategy | None = None,
                 why: Explanation | None = None) -> SynthesisResult: ...


class SymbolicEngine:
    """The BDD game (DFTS relation built once) solved for any subset of the guarantees."""

    def __init__(self, mission: Mission, dfts: Dfts, space: bdd_game.Space,
                 compiler: bdd_game.Compiler, progress: Progress | None = None) -> None:
        self.mission, self.dfts, self.space, self.compiler = mission, dfts, space, compiler
        self.rel, self.valid = bdd_game.dfts_relation(space, dfts)
        self.progress = progress
        self._solved: dict[tuple[int, ...], Solution] = {}

    def game(self, chosen: Sequence[int] | None = None,
             assumptions: Sequence[int] | None = None) -> bdd_game.Game:
        clauses = bdd_game.formulas(self.space, chosen, self.compiler, assumptions)
        return bdd_game.Game(self.mission, self.dfts, self.space, self.rel,
                             self.valid & clauses.input_types, clauses)

    def solve(self, chosen: Sequence[int] | None = None) -> Solution:
        from swarmspec.synthesis import fixpoint

        key = tuple(range(len(self.mission.guarantees)) if chosen is None else chosen)
        if key not in self._solved:
            self._solved[key] = fixpoint.solve(self.game(key), self.progress)
        return self._solved[key]


class ExplicitEngine:
    """The numpy game, solved for any subset of the guarantees; answers read as BDDs."""

    def __init__(self, mission: Mission, dfts: Dfts, space: bdd_game.Space) -> None:
        from swarmspec.synthesis.explicit import ExplicitGame

        self.mission, self.space = mission, space
        self.game = ExplicitGame(mission, dfts)

    def solve(self, chosen: Sequence[int] | None = None) -> ExplicitSolution:
        from swarmspec.synthesis.explicit import ExplicitSolution

        chosen = list(range(len(self.mission.guarantees)) if chosen is None else chosen)
        if chosen != self.game.chosen:
            self.game.select_guarantees(chosen)
        z, per_goal = self.game.solve()
        return ExplicitSolution(self.game, z, per_goal, self.space)


def _cross_check(engine: SymbolicEngine, solved: Solution, explicit: ExplicitEngine) -> None:
    """The explicit winning set must equal the BDD one on the states that exist."""
    from swarmspec.synthesis.bdd_game import F, X, Y, bitmap_bdd

    eg = explicit.game
    z, _ = eg.solve()
    mission = eg.mission
    shape = tuple(len(i.domain) for i in mission.inputs) + eg.dfts.exists.shape
    table = np.zeros(shape, dtype=bool)
    zz = z.reshape(eg.S, eg.V)
    for v, values in enumerate(eg.valuations):
        key = tuple(inp.domain.index(val) for inp, val in zip(mission.inputs, values,
                                                              strict=True))
        table[key][eg.st_f, eg.st_c, eg.st_r] = zz[:, v]
    names = [*engine.space.inputs, F, X, Y]
    if (solved.z & engine.valid) != (bitmap_bdd(engine.space, table, names) & engine.valid):
        raise InternalError("the explicit and the BDD game disagree on the winning set")


def _game(mission: Mission, abstraction: Abstraction, backend: str, cross_check: bool,
          progress: Progress | None = None) -> SynthesisResult:
    """The bdd and explicit back ends: solve, explain or extract the strategy."""
    clock = Stopwatch(abstraction.timings)
    d = abstraction.dfts
    size = explicit_size(mission, d)

    def results(stats: GameStats) -> Results:
        def result(ok: bool, strategy: Strategy | None = None,
                   why: Explanation | None = None) -> SynthesisResult:
            return SynthesisResult(ok, strategy, d.num_states, d.num_edges, clock.timings, why,
                                   backend, stats)
        return result

    space = bdd_game.Space(mission)
    compiler = bdd_game.Compiler(space)
    clauses = bdd_game.formulas(space, None, compiler)
    starts, missing = start_states(mission, d, clauses)
    if missing:
        return results(GameStats(size))(False, why=Explanation("start-missing", missing))
    engine: SymbolicEngine | ExplicitEngine
    solved: Solved
    if backend == "bdd":
        _stage(progress, "bdd game")
        engine = SymbolicEngine(mission, d, space, compiler, progress)
        nodes = len(engine.rel)
        clock.lap("bdd game")
        solution = engine.solve()
        layers = tuple(len(goal.ys) for goal in solution.per_goal)
        clock.lap("fixpoint")
        checked = _maybe_cross_check(engine, solution, cross_check, progress, size)
        if checked == "agreed":
            clock.lap("cross-check")
        stats = GameStats(size, nodes, solution.rounds, layers, checked)
        solved = solution
    else:
        if size > EXPLICIT_MAX:
            raise GameTooLarge(
                f"the explicit game would have {size:,} states x "
                f"valuations^2, more than {EXPLICIT_MAX:,}: use the default back end, which "
                "keeps the inputs symbolic")
        _stage(progress, "explicit game")
        engine = ExplicitEngine(mission, d, space)
        clock.lap("explicit game")
        solved = engine.solve()
        clock.lap("explicit layers")
        stats = GameStats(size)
    return _decide(mission, d, clauses, starts, engine, solved, clock, results(stats), progress)


def _stage(progress: Progress | None, stage: str) -> None:
    if progress is not None:
        progress(stage, "")


def _maybe_cross_check(engine: SymbolicEngine, solved: Solution, wanted: bool,
                       progress: Progress | None, size: int) -> str:
    if not wanted:
        return "off"
    if size > EXPLICIT_LIMIT:
        return (f"skipped: the explicit game would have {size} states x valuations^2, "
                f"more than {EXPLICIT_LIMIT}")
    _stage(progress, "cross-check")
    _cross_check(engine, solved, ExplicitEngine(engine.mission, engine.dfts, engine.space))
    return "agreed"


def _decide(mission: Mission, d: Dfts, clauses: bdd_game.Formulas, starts: list[Start],
            engine: SymbolicEngine | ExplicitEngine, solved: Solved, clock: Stopwatch,
            result: Results, progress: Progress | None
            ) -> SynthesisResult:
    """Explain a lost start, check the initial guarantees, or extract the strategy."""
    space = clauses.space
    if losing(starts, solved):
        why = explain(mission, space, starts, engine.solve)
        clock.lap("explain")
        return result(False, why=why)
    for clause in mission.guarantees:
        if clause.kind is ClauseKind.INIT:
            holds = clauses.compiler.compile(clause.body)
            for start in starts:
                bits = space.assignment({bdd_game.F: start.state[0], bdd_game.X: start.cell[0],
                                         bdd_game.Y: start.cell[1]})
                bad = start.inputs & ~space.bdd.let(bits, holds)
                if bad != space.bdd.false:
                    return result(False, why=Explanation(
                        "init-guarantee", "the initial guarantee does not hold at "
                                          f"{start_text(mission, space, start, bad)}",
                        (clause,)))
    _stage(progress, "strategy")

    def report(nodes: int) -> None:
        if progress is not None:
            progress("strategy", f"{nodes} nodes")

    strategy = extract(mission, d, clauses, solved, [s.cell for s in starts], report)
    clock.lap("strategy")
    return result(True, strategy)


def _tulip(mission: Mission, abstraction: Abstraction, backend: str,
           cross_check: bool, progress: Progress | None = None) -> SynthesisResult:
    from swarmspec.synthesis import tulip_backend

    return tulip_backend.synthesize(mission, abstraction.dfts).as_result()


def _omega(mission: Mission, abstraction: Abstraction, backend: str,
           cross_check: bool, progress: Progress | None = None) -> SynthesisResult:
    from swarmspec.synthesis import omega_backend

    return omega_backend.synthesize(mission, abstraction.dfts).as_result()


@dataclass(frozen=True)
class Backend:
    """A way to solve the game."""

    description: str
    run: Callable[[Mission, Abstraction, str, bool, Progress | None], SynthesisResult]
    explains: bool = True
    """Whether an unrealizable verdict comes with the guarantee core that `explain`, the
    reason classes and the counter-play start from."""


BACKENDS: dict[str, Backend] = {
    "bdd": Backend("the BDD game (dd/CUDD, inputs symbolic) solved by swarmspec's GR(1) "
                     "fixpoint, cross-checked against the explicit game on small games "
                     "(default)", _game),
    "explicit": Backend("the explicit numpy game alone", _game),
    "omega": Backend("omega's own GR(1) solver and strategy construction (omega.games.gr1), "
                     "a second symbolic engine (realizability and transducer size)", _omega,
                     explains=False),
    "tulip": Backend("TuLiP, the reference tool (slow; realizability and strategy size)",
                     _tulip, explains=False),
}


class UnknownBackend(ValueError):
    """A back end name that is not in BACKENDS."""


def check_backend(backend: str) -> None:
    """Raise UnknownBackend unless `backend` is a key of BACKENDS."""
    if backend not in BACKENDS:
        raise UnknownBackend(f"unknown back end '{backend}'; the back ends are: "
                             f"{', '.join(BACKENDS)}")


def synthesize(mission: Mission, backend: str = "bdd", cross_check: bool = True,
               abstraction: Abstraction | None = None, progress: Progress | None = None
               ) -> SynthesisResult:
    """Synthesize a strategy for `mission` with `backend` (a key of BACKENDS), on its
    abstraction (built here when not given); `progress(stage, detail)` is called as
    long stages advance."""
    check_backend(backend)
    if abstraction is None:
        from swarmspec.abstraction.feasibility import abstract

        abstraction = abstract(mission)
    return BACKENDS[backend].run(mission, abstraction, backend, cross_check, progress)
