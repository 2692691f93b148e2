"""A second symbolic engine: the mission solved by omega's own GR(1) solver.

Built independently of `bdd_game.py`/`fixpoint.py` (only the DFTS and the
mission are shared): the game is an `omega.symbolic.temporal.Automaton`
whose system owns the cell (`x`, `y`) and the formation index (`f`) and whose
environment owns the inputs (`e<k>`: boolean, or an integer index into the
enum domain). Clause bodies are folded (`formula.fold`) straight into BDDs
of the automaton's manager; regions and DFTS edges are cell sets built per
column from runs of rows (`y \\in a..b`), and moves from omega's arithmetic
(`x' = x + 1`). omega's defaults are kept (CUDD with dynamic reordering).

Semantics, matched to swarmspec's (docs/semantics.md): `moore = False`
(Mealy: the system reads the next inputs), `plus_one = False` (the
implication form: a run in which the environment breaks a safety
assumption is won by the system), `qinit = '\\A \\A'` with the start states
(every start cell in the start formation) and the admissible initial inputs
in the environment's initial condition, so that every one must be winning.
The enum inputs' domains are safety assumptions on the next inputs (omega's
integers range over all their bit patterns). Initial guarantees are checked
on the start states directly, after the game (omega requires SysInit = TRUE
under '\\A \\A'), in the order swarmspec checks them, so both report the same
kind of explanation.

`gr1.solve_streett_game` gives the winning set and its iterates;
`gr1.is_realizable` checks the initial condition; `gr1.make_streett_transducer`
builds the strategy as an action over (state, inputs, goal counter `_goal`,
next state, next inputs, next counter). It stays symbolic: no explicit
`Strategy` is made from it, and its size is the BDD node count of that action.
"""

from __future__ import annotations

import contextlib
import io
import time
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from swarmspec import formula as fm
from swarmspec.abstraction.dfts import DIRECTIONS, Dfts, region_table
from swarmspec.mission import Cell, Clause, ClauseKind, Mission
from swarmspec.synthesis.bdd import Node
from swarmspec.synthesis.result import Explanation, OmegaStats, SynthesisResult

X, Y, F = "x", "y", "f"
SHIFTS = {(1, 0): f"({X}' = {X} + 1) /\\ ({Y}' = {Y})",
          (-1, 0): f"({X}' = {X} - 1) /\\ ({Y}' = {Y})",
          (0, 1): f"({Y}' = {Y} + 1) /\\ ({X}' = {X})",
          (0, -1): f"({Y}' = {Y} - 1) /\\ ({X}' = {X})"}
"""The cell change of each move direction, in omega's integer arithmetic."""


def input_var(k: int) -> str:
    return f"e{k}"


@dataclass(frozen=True)
class OmegaResult:
    realizable: bool
    stats: OmegaStats
    states: int
    edges: int
    timings: dict[str, float] = field(default_factory=dict)
    reason: str = ""
    kind: str = "omega"
    """The explanation's kind: 'start-missing', 'init-guarantee' or 'omega' (a lost game)."""
    core: tuple[Clause, ...] = ()
    automaton: Any = field(default=None, repr=False, compare=False)
    """The solved omega automaton (transducer in `action['impl']`); None if none was built."""
    winning: Node | None = field(default=None, repr=False, compare=False)
    """The winning set: a BDD in the automaton's manager over state and inputs."""

    @property
    def transducer_nodes(self) -> int:
        return self.stats.transducer_nodes

    def as_result(self) -> SynthesisResult:
        why = None if self.realizable else Explanation(
            self.kind, self.reason or "omega finds the mission unrealizable", self.core)
        return SynthesisResult(self.realizable, None, self.states, self.edges, self.timings,
                               why, "omega", self.stats)


class Model:
    """The mission's game as an omega automaton (variables, actions, liveness, init)."""

    def __init__(self, mission: Mission, d: Dfts) -> None:
        from omega.symbolic import temporal as trl

        self.mission, self.dfts = mission, d
        self.inputs = [input_var(k) for k in range(len(mission.inputs))]
        aut = trl.Automaton()
        domains: dict[str, str | tuple[int, int]] = {}
        for var, inp in zip(self.inputs, mission.inputs, strict=True):
            domains[var] = "bool" if inp.is_bool else (0, len(inp.domain) - 1)
        grid = mission.grid
        domains[F] = (0, len(d.formations) - 1)
        domains[X] = (0, grid.columns - 1)
        domains[Y] = (0, grid.rows - 1)
        aut.declare_variables(**domains)
        aut.varlist = {"env": list(self.inputs), "sys": [F, X, Y]}
        aut.prime_varlists()
        aut.moore, aut.plus_one, aut.qinit = False, False, r"\A \A"
        self.aut = aut
        self._exprs: dict[str, Node] = {}
        self._rows: dict[tuple[bool, tuple[tuple[int, int], ...]], Node] = {}
        self._regions: dict[tuple[str, bool], Node] = {}
        self.algebra: fm.Algebra[Node] = fm.bitwise(lambda v: aut.true if v else aut.false,
                                                    lambda a, b: a.equiv(b))
        self._build()

    def expr(self, text: str) -> Node:
        """omega's BDD of a formula text, cached (parsing is the slow part)."""
        if text not in self._exprs:
            self._exprs[text] = self.aut.add_expr(text)
        return self._exprs[text]

    def cells(self, table: np.ndarray, primed: bool = False) -> Node:
        """The cells where `table[c, r]` holds, per column as runs of rows (few on maps)."""
        p = "'" if primed else ""
        u: Node = self.aut.false
        for c in np.flatnonzero(table.any(axis=1)):
            rows = np.flatnonzero(table[c])
            breaks = np.flatnonzero(np.diff(rows) > 1)
            starts = [int(rows[0]), *(int(rows[b + 1]) for b in breaks)]
            ends = [*(int(rows[b]) for b in breaks), int(rows[-1])]
            key = (primed, tuple(zip(starts, ends, strict=True)))
            if key not in self._rows:
                v = self.aut.false
                for a, b in key[1]:
                    v |= self.expr(f"{Y}{p} \\in {a}..{b}")
                self._rows[key] = v
            u |= self.expr(f"{X}{p} = {int(c)}") & self._rows[key]
        return u

    def region(self, name: str, primed: bool) -> Node:
        key = (name, primed)
        if key not in self._regions:
            self._regions[key] = self.cells(region_table(self.mission, name), primed)
        return self._regions[key]

    def atom(self, f: fm.Atom | fm.Compare, primed: bool) -> Node:
        p = "'" if primed else ""
        if isinstance(f, fm.Compare):
            k = next(i for i, inp in enumerate(self.mission.inputs) if inp.name == f.name)
            u = self.expr(f"{self.inputs[k]}{p} = {self.mission.inputs[k].domain.index(f.value)}")
            return u if f.op == "==" else ~u
        if f.kind == "region":
            return self.region(f.name, primed)
        if f.kind == "formation":
            return self.expr(f"{F}{p} = {self.dfts.formations.index(f.name)}")
        if f.kind == "input":
            k = next(i for i, inp in enumerate(self.mission.inputs) if inp.name == f.name)
            return self.expr(f"{self.inputs[k]}{p}")
        raise ValueError(f"unresolved atom '{f.name}'")

    def compile(self, body: fm.Formula) -> Node:
        """The BDD of a clause body (`next` primes the atoms under it)."""
        return fm.fold(body, self.atom, self.algebra)

    def conjoin(self, bodies: Iterable[fm.Formula]) -> Node:
        u: Node = self.aut.true
        for body in bodies:
            u &= self.compile(body)
        return u

    def dfts_action(self) -> Node:
        """The DFTS edges (stay, moves, switches) as an action over (state, next state)."""
        d = self.dfts
        same_cell = self.expr(f"({X}' = {X}) /\\ ({Y}' = {Y})")
        u: Node = self.aut.false
        for f in range(len(d.formations)):
            here = self.expr(f"{F} = {f}")
            keep = here & self.expr(f"{F}' = {f}")
            u |= keep & same_cell & self.cells(d.exists[f])
            for k, (_, delta) in enumerate(DIRECTIONS):
                if d.moves[f, k].any():
                    u |= keep & self.expr(SHIFTS[delta]) & self.cells(d.moves[f, k])
            for g in range(len(d.formations)):
                if g != f and d.switches[f, g].any():
                    u |= (here & self.expr(f"{F}' = {g}") & same_cell
                          & self.cells(d.switches[f, g]))
        return u

    def _build(self) -> None:
        m, aut = self.mission, self.aut
        assume, guarantee = m.assumptions, m.guarantees
        types_now, types_next, declared = aut.true, aut.true, aut.true
        for var, inp in zip(self.inputs, m.inputs, strict=True):
            if not inp.is_bool:
                top = len(inp.domain) - 1
                types_now &= self.expr(f"{var} \\in 0..{top}")
                types_next &= self.expr(f"{var}' \\in 0..{top}")
            if inp.initial is not None:
                declared &= (self.expr(f"{var} = {inp.domain.index(inp.initial)}")
                             if not inp.is_bool else
                             self.expr(var if inp.initial else f"~ {var}"))
        table = np.zeros((m.grid.columns, m.grid.rows), dtype=bool)
        for c, r in m.start.cells:
            table[c, r] = True
        self.start = (self.cells(table)
                      & self.expr(f"{F} = {self.dfts.formations.index(m.start.formation)}"))
        self.init_inputs = (declared & types_now
                            & self.conjoin(c.body for c in assume if c.kind is ClauseKind.INIT))
        self.action = self.dfts_action()
        aut.init["env"] = self.start & self.init_inputs
        aut.init["sys"] = aut.true
        aut.action["env"] = types_next & self.conjoin(
            c.body for c in assume if c.kind is ClauseKind.SAFETY)
        aut.action["sys"] = self.action & self.conjoin(
            c.body for c in guarantee if c.kind is ClauseKind.SAFETY)
        # GR(1) as Streett(1): (/\ []<> J) => (/\ []<> G) is (\/ <>[] ~J) \/ (/\ []<> G);
        # omega wants both lists non-empty: no J gives <>[] FALSE, no G gives []<> TRUE
        aut.win["<>[]"] = [~self.compile(c.body) for c in assume
                           if c.kind is ClauseKind.LIVENESS] or [aut.false]
        aut.win["[]<>"] = [self.compile(c.body) for c in guarantee
                           if c.kind is ClauseKind.LIVENESS] or [aut.true]
        self.init_guarantees = [c for c in guarantee if c.kind is ClauseKind.INIT]

    def start_text(self, cell: Cell, inputs: Node) -> str:
        """`start (c,r) F`, with an input valuation from `inputs` (over the inputs only)."""
        m = self.mission
        text = f"start ({cell[0]},{cell[1]}) {m.start.formation}"
        if not m.inputs:
            return text
        values = self.aut.pick(inputs, care_vars=self.inputs) or {}
        parts = []
        for var, inp in zip(self.inputs, m.inputs, strict=True):
            v = values.get(var, 0)
            value = bool(v) if inp.is_bool else inp.domain[int(v)]
            parts.append(f"{inp.name} = {str(value).lower() if inp.is_bool else value}")
        return f"{text} with {', '.join(parts)}"

    def at_start(self, cell: Cell, u: Node) -> Node:
        """`u` at start cell `cell` in the start formation (over the inputs)."""
        f = self.dfts.formations.index(self.mission.start.formation)
        here: Node = self.aut.let({F: f, X: cell[0], Y: cell[1]}, u)  # omega's let: integers
        return here

    def first_start(self, u: Node) -> str:
        """The first start (cells sorted) where `u` holds for some inputs, as text."""
        for cell in sorted(self.mission.start.cells):
            here = self.at_start(cell, self.init_inputs & u)
            if here != self.aut.false:
                return self.start_text(cell, here)
        return "the start"


class Clock:
    """Per-stage wall times."""

    def __init__(self) -> None:
        self.timings: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, stage: str) -> None:
        now = time.perf_counter()
        self.timings[stage] = round(now - self._t, 4)
        self._t = now


def synthesize(mission: Mission, dfts: Dfts) -> OmegaResult:
    """omega's GR(1) verdict on the game over `dfts`, with its transducer when realizable."""
    from omega.games import gr1

    clock = Clock()
    n, e = dfts.num_states, dfts.num_edges
    form = mission.start.formation
    for cell in sorted(mission.start.cells):
        if not dfts.has_state(cell, form):
            from swarmspec.abstraction.explain import why_missing

            return OmegaResult(False, OmegaStats(), n, e, clock.timings,
                               f"the start state ({cell[0]},{cell[1]}) {form} is not in the "
                               f"transition system: {why_missing(mission, cell, form)}",
                               "start-missing")
    model = Model(mission, dfts)
    aut = model.aut
    action_nodes = len(aut.action["sys"])
    clock.lap("omega model")
    z, yij, xijk = gr1.solve_streett_game(aut)
    solved = OmegaStats(0, action_nodes, len(z), tuple(len(yj) for yj in yij))
    clock.lap("omega solve")

    def lost(reason: str, kind: str = "omega", core: tuple[Clause, ...] = ()) -> OmegaResult:
        return OmegaResult(False, solved, n, e, clock.timings, reason, kind, core, aut, z)

    # omega prints why the initial condition fails (to stdout, which `--json` output owns);
    # the reason names a losing start instead
    with contextlib.redirect_stdout(io.StringIO()):
        ok = gr1.is_realizable(z, aut)
    clock.lap("omega initial condition")
    if not ok:
        return lost(f"omega's GR(1) solver finds {model.first_start(~z)} losing")
    for clause in model.init_guarantees:
        bad = ~model.compile(clause.body)
        if (aut.init["env"] & bad) != aut.false:
            return lost(f"the initial guarantee does not hold at {model.first_start(bad)}",
                        "init-guarantee", (clause,))
    if aut.init["env"] == aut.false:
        # no admissible start (the initial assumptions exclude every one): won vacuously,
        # and omega's construction would have nothing to start from
        return OmegaResult(True, replace(solved, no_admissible_start=True), n, e,
                           clock.timings, automaton=aut, winning=z)
    with contextlib.redirect_stdout(io.StringIO()):
        impl = gr1.make_streett_transducer(z, yij, xijk, aut)
    clock.lap("omega transducer")
    return OmegaResult(True, replace(solved, transducer_nodes=len(impl)), n, e, clock.timings,
                       automaton=aut, winning=z)
