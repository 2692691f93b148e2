"""The reference back end: the same mission synthesized with TuLiP.

Built independently of `game.py`/`synth.py` (only the DFTS is shared): the
DFTS becomes a `tulip.transys.FTS` owned by the system, labelled with one
atomic proposition per region (`r<k>`) and per formation (`fm<k>`); inputs
become environment variables (`e<k>`: boolean, or an integer index into the
enum domain); clauses become `GRSpec` strings. Internal names are used so that
no user identifier can clash with TuLiP's syntax.

Semantics, matched to swarmspec's: `moore = False` (Mealy: the system reads
the next inputs), `plus_one = False` (the implication form: a run in which
the environment breaks a safety assumption is won by the system, as in
omega's `step`), `qinit = '\\A \\A'` (every initial state must be winning;
TuLiP moves the FTS's initial states, i.e. the start cells in the start
formation, into the environment's initial condition, so every start cell is
quantified universally, like every admissible initial input valuation).
Initial guarantees are checked directly on the labelled start states (omega
requires SysInit = TRUE under '\\A \\A').
"""

from __future__ import annotations

import itertools
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from swarmspec import formula as fm
from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction import feasibility
from swarmspec.mission import ClauseKind, Mission
from swarmspec.synthesis.result import Explanation, SynthesisResult, TulipStats

RECURSION_LIMIT = 1_000_000


@dataclass(frozen=True)
class TulipResult:
    realizable: bool
    strategy_nodes: int
    states: int
    edges: int
    timings: dict[str, float] = field(default_factory=dict)
    reason: str = ""

    def as_result(self) -> SynthesisResult:
        why = None if self.realizable else Explanation("tulip", self.reason or
                                                       "TuLiP finds the mission unrealizable")
        return SynthesisResult(self.realizable, None, self.states, self.edges, self.timings,
                               why, "tulip", TulipStats(self.strategy_nodes))


class Names:
    def __init__(self, mission: Mission):
        self.mission = mission
        self.region = {r.name: f"r{k}" for k, r in enumerate(mission.regions)}
        self.formation = {f.name: f"fm{k}" for k, f in enumerate(mission.formations)}
        self.input = {i.name: f"e{k}" for k, i in enumerate(mission.inputs)}

    def state(self, cell: tuple[int, int], formation: str) -> str:
        return f"c{cell[0]}_{cell[1]}_{self.formation[formation]}"

    def text(self, f: fm.Formula) -> str:
        """TuLiP syntax for a clause body (`next` pushed down to the atoms)."""
        return fm.fold(f, self._atom_text, TULIP_SYNTAX)

    def _atom_text(self, f: fm.Atom | fm.Compare, primed: bool) -> str:
        if isinstance(f, fm.Compare):
            k = self.mission.input(f.name).domain.index(f.value)
            eq = f"({self.input[f.name]} = {k})"
            text = eq if f.op == "==" else f"(! {eq})"
        elif f.kind == "region":
            text = self.region[f.name]
        elif f.kind == "formation":
            text = self.formation[f.name]
        else:
            text = self.input[f.name]
        return f"(X {text})" if primed else text


TULIP_SYNTAX: fm.Algebra[str] = fm.Algebra(
    const=lambda v: "True" if v else "False",
    not_=lambda a: f"(! {a})",
    and_=lambda a, b: f"({a} && {b})",
    or_=lambda a, b: f"({a} || {b})",
    iff=lambda a, b: f"({a} <-> {b})",
)
"""Formulas as TuLiP's GR(1) syntax."""


def _holds_on_labels(f: fm.Formula, labels: set[str], values: dict[str, fm.Value]) -> bool:
    """A state formula over a labelled FTS state and input values."""
    def leaf(atom: fm.Atom | fm.Compare, primed: bool) -> bool:
        if isinstance(atom, fm.Compare):
            return bool(values[atom.name] == atom.value) == (atom.op == "==")
        return values[atom.name] is True if atom.kind == "input" else atom.name in labels

    return fm.evaluate(f, leaf)


def build(mission: Mission, d: dfts_mod.Dfts) -> tuple[Any, Any, Names]:
    from tulip import spec, transys
    names = Names(mission)
    ts = transys.FTS()
    ts.owner = "sys"
    ts.atomic_propositions.add_from(sorted({*names.region.values(), *names.formation.values()}))
    for cell, form in d.states():
        aps = {names.region[r] for r in mission.regions_of(cell)} | {names.formation[form]}
        ts.states.add(names.state(cell, form), ap=aps)
    for state in d.states():
        for _, nxt in d.successors(state):
            ts.transitions.add(names.state(*state), names.state(*nxt))
    for cell in mission.start.cells:
        ts.states.initial.add(names.state(cell, mission.start.formation))
    env_vars: dict[str, str | tuple[int, int]] = {}
    env_init: list[str] = []
    for inp in mission.inputs:
        var = names.input[inp.name]
        env_vars[var] = "boolean" if inp.is_bool else (0, len(inp.domain) - 1)
        if inp.initial is not None:
            if inp.is_bool:
                env_init.append(var if inp.initial else f"(! {var})")
            else:
                env_init.append(f"({var} = {inp.domain.index(inp.initial)})")
    env_safety: list[str] = []
    env_prog: list[str] = []
    sys_safety: list[str] = []
    sys_prog: list[str] = []
    for c in mission.assumptions:
        text = names.text(c.body)
        {ClauseKind.INIT: env_init, ClauseKind.SAFETY: env_safety,
         ClauseKind.LIVENESS: env_prog}[c.kind].append(text)
    for c in mission.guarantees:
        if c.kind is ClauseKind.SAFETY:
            sys_safety.append(names.text(c.body))
        elif c.kind is ClauseKind.LIVENESS:
            sys_prog.append(names.text(c.body))
    gr = spec.GRSpec(env_vars=env_vars, env_init=env_init, env_safety=env_safety,
                     env_prog=env_prog, sys_safety=sys_safety, sys_prog=sys_prog)
    gr.moore = False
    gr.plus_one = False
    gr.qinit = r"\A \A"
    return ts, gr, names


def _initial_guarantees_hold(mission: Mission, d: dfts_mod.Dfts) -> bool:
    inits = [c.body for c in mission.guarantees if c.kind is ClauseKind.INIT]
    if not inits:
        return True
    init_assume = [c.body for c in mission.assumptions if c.kind is ClauseKind.INIT]
    form = mission.start.formation
    for cell in mission.start.cells:
        labels = set(d.labels((cell, form)))
        for combo in itertools.product(*(i.domain for i in mission.inputs)):
            values = dict(zip((i.name for i in mission.inputs), combo, strict=True))
            if any(i.initial is not None and values[i.name] != i.initial
                   for i in mission.inputs):
                continue
            if not all(_holds_on_labels(a, labels, values) for a in init_assume):
                continue
            if not all(_holds_on_labels(g, labels, values) for g in inits):
                return False
    return True


def synthesize(mission: Mission, d: dfts_mod.Dfts | None = None,
               strategy: bool = True) -> TulipResult:
    """Run TuLiP on the mission's abstraction `d` (the QP-feasible DFTS, built here when not
    given); `strategy=False` only checks realizability."""
    from tulip import synth
    sys.setrecursionlimit(max(sys.getrecursionlimit(), RECURSION_LIMIT))
    timings: dict[str, float] = {}
    t = time.perf_counter()
    if d is None:
        d, _ = feasibility.feasible_dfts(mission)
    missing = [c for c in mission.start.cells if not d.has_state(c, mission.start.formation)]
    if missing:
        return TulipResult(False, 0, d.num_states, d.num_edges, timings,
                           "a start state is not in the transition system")
    if not _initial_guarantees_hold(mission, d):
        return TulipResult(False, 0, d.num_states, d.num_edges, timings,
                           "an initial guarantee fails at the start")
    ts, gr, _ = build(mission, d)
    timings["tulip model"] = round(time.perf_counter() - t, 4)
    t = time.perf_counter()
    if strategy:
        machine = synth.synthesize(gr, sys=ts, solver="omega")
        ok = machine is not None
        nodes = 0 if machine is None else max(0, len(machine.states) - 1)
    else:
        ok = bool(synth.is_realizable(gr, sys=ts, solver="omega"))
        nodes = 0
    timings["tulip synthesis"] = round(time.perf_counter() - t, 4)
    return TulipResult(ok, nodes, d.num_states, d.num_edges, timings)
