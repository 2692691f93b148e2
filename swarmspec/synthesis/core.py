"""Why the game is lost: the admissible starts, and a minimal unrealizable set of guarantees.

Starts are checked per start cell on the initial inputs as a BDD over the
input bits (every valuation the declared values and the initial assumptions
allow), so no valuation is listed. The core is found deletion-based with the
engine that decided: each guarantee is dropped in turn and stays dropped if
the rest is still unrealizable.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from swarmspec.abstraction.dfts import Dfts
from swarmspec.abstraction.explain import why_missing
from swarmspec.controller.program import StateKey
from swarmspec.formula import Value
from swarmspec.mission import Cell, ClauseKind, Mission
from swarmspec.synthesis.bdd import Node
from swarmspec.synthesis.bdd_game import F, Formulas, Space, X, Y
from swarmspec.synthesis.extract import Solved
from swarmspec.synthesis.result import Explanation

Verdict = Callable[[Sequence[int]], Solved]
"""Solve the game with a subset of the guarantees (indices into mission.guarantees)."""


@dataclass(frozen=True)
class Start:
    """A start cell, its DFTS state in the start formation and its admissible initial
    inputs (a BDD over the input bits; false when no valuation is admissible)."""

    cell: Cell
    state: StateKey
    inputs: Node


def start_states(mission: Mission, dfts: Dfts, clauses: Formulas
                 ) -> tuple[list[Start], str | None]:
    """Every start cell with its admissible initial inputs, or the reason a start state is
    missing from the DFTS."""
    space = clauses.space
    f0 = mission.start.formation
    k = mission.formation_names.index(f0)
    out = []
    for cell in sorted(mission.start.cells):
        if not dfts.has_state(cell, f0):
            reason = why_missing(mission, cell, f0)
            return [], (f"the start state ({cell[0]},{cell[1]}) {f0} is not in the transition "
                        f"system: {reason}")
        bits = space.assignment({F: k, X: cell[0], Y: cell[1]})
        out.append(Start(cell, (k, *cell), space.bdd.let(bits, clauses.init_inputs)))
    return out, None


def first_valuation(space: Space, u: Node) -> tuple[Value, ...]:
    """The first input valuation (in the order of the domains' product) in `u` (not false)."""
    bdd = space.bdd
    values = []
    for k, inp in enumerate(space.mission.inputs):
        for v, value in enumerate(inp.domain):
            part = bdd.let(space.assignment({space.inputs[k]: v}), u)
            if part != bdd.false:
                values.append(value)
                u = part
                break
    return tuple(values)


def count(space: Space, u: Node) -> int:
    """How many input valuations `u` holds."""
    bits = space.all_bits(space.inputs)
    return int(space.bdd.count(u, nvars=len(bits))) if bits else int(u == space.bdd.true)


def losing(starts: Sequence[Start], solved: Solved) -> list[tuple[Start, Node]]:
    """(start, its losing initial inputs) for every start with some."""
    out = []
    for start in starts:
        lost = start.inputs & ~solved.winning(start.state)
        if lost != lost.bdd.false:
            out.append((start, lost))
    return out


def _valuation_text(mission: Mission, values: tuple[Value, ...]) -> str:
    parts = []
    for inp, val in zip(mission.inputs, values, strict=True):
        parts.append(f"{inp.name} = {str(val).lower() if isinstance(val, bool) else val}")
    return ", ".join(parts) or "no inputs"


def start_text(mission: Mission, space: Space, start: Start, inputs: Node) -> str:
    text = f"start ({start.cell[0]},{start.cell[1]}) {mission.start.formation}"
    if mission.inputs:
        text += f" with {_valuation_text(mission, first_valuation(space, inputs))}"
    return text


def explain(mission: Mission, space: Space, starts: Sequence[Start], solve: Verdict
            ) -> Explanation:
    """Why the (full) game is lost from some start; minimal unrealizable guarantee set."""
    all_g = list(range(len(mission.guarantees)))
    safety = [i for i in all_g if mission.guarantees[i].kind is ClauseKind.SAFETY]
    liveness = [i for i in all_g if mission.guarantees[i].kind is ClauseKind.LIVENESS]

    def lost(chosen: Sequence[int]) -> list[tuple[Start, Node]]:
        return losing(starts, solve(chosen))

    losing_safety = lost(safety)
    if losing_safety:
        core, kind, example = list(safety), "safety", losing_safety
    else:
        core, kind = list(all_g), "liveness"
        example = lost(all_g)
    # deletion-based minimisation: liveness guarantees first, then safety ones
    for i in [g for g in core if g in liveness] + [g for g in core if g in safety]:
        trial = [g for g in core if g != i]
        if lost(trial):
            core = trial
    full = lost(all_g)
    n_lost = sum(count(space, u) for _, u in full)
    n_starts = sum(count(space, s.inputs) for s in starts)
    clauses = tuple(mission.guarantees[i] for i in core)
    where = start_text(mission, space, *example[0]) if example else "the start"
    if n_lost == n_starts and n_lost > 1:
        where = f"every start ({n_lost} start states and input valuations, e.g. {where})"
    if kind == "safety":
        msg = (f"the environment can force a safety violation from {where}: the safety "
               "guarantees cannot all be kept")
    else:
        n = sum(1 for c in clauses if c.kind is ClauseKind.LIVENESS)
        msg = (f"from {where}, {'a liveness guarantee' if n == 1 else 'the liveness guarantees'}"
               f" below cannot be met (the safety guarantees alone are realizable)")
    return Explanation(kind, msg, clauses)
