"""A mission's GR(1) game in slugs' input format (`.slugsin`), for the synthesis benchmark.

slugs (Ehlers and Raman, CAV 2016; github.com/VerifiableRobotics/slugs) is a
C++ GR(1) synthesizer on CUDD. It is not a dependency: docs/performance.md
says how to build it, and `benchmarks/synthesis.py --slugs PATH` runs it.

The game is the one swarmspec solves, built by `swarmspec.synthesis.bdd_game`
from the same (QP-pruned) DFTS, and written as the BDDs themselves: each BDD
is one slugs memory buffer (`$ n f0 ... f(n-1)`) with one `ite` per node, so
slugs reads exactly swarmspec's relations, linear in their size, with no
formula blow-up. Variables are the same bits, declared in swarmspec's order
(slugs pairs every bit with its primed copy, as swarmspec interleaves them);
slugs then reorders dynamically (its default).

Semantics match docs/semantics.md: the environment moves first and the
system reads the new inputs (slugs' standard GR(1) game); with
`--sysInitRoboticsSemantics` every position allowed by ENV_INIT and SYS_INIT
must be winning, as `start REGION F` requires of every start cell and
admissible initial valuation. The initial inputs go into ENV_INIT (their
declared values and domains), the start states and the initial assumptions
into SYS_INIT (which may read both).
"""

from __future__ import annotations

from typing import Any

from swarmspec.abstraction.dfts import Dfts
from swarmspec.mission import ClauseKind, Mission
from swarmspec.synthesis import bdd_game as game


def slugs_name(bit: str) -> str:
    """`_x_3` -> `xb3`, `_i2` -> `i2`, `_i1_0'` -> `i1b0'` (slugs: plain identifiers)."""
    return bit.lstrip("_").replace("_", "b")


def formula(space: game.Space, u: Any) -> str:
    """`u` as a slugs memory buffer: one `ite` per BDD node, children first."""
    bdd = space.bdd
    if u == bdd.true:
        return "1"
    if u == bdd.false:
        return "0"
    index: dict[Any, int] = {}
    entries: list[str] = []

    def ref(w: Any) -> str:
        if w == bdd.true:
            return "1"
        if w == bdd.false:
            return "0"
        regular = ~w if w.negated else w
        text = f"? {index[regular]}"
        return f"! {text}" if w.negated else text

    root = ~u if u.negated else u
    stack = [(root, False)]
    while stack:
        w, expanded = stack.pop()
        if w in index:
            continue
        level, low, high = bdd.succ(w)
        children = [c for c in (low, high) if c != bdd.true and c != bdd.false]
        regular = [~c if c.negated else c for c in children]
        if not expanded and any(c not in index for c in regular):
            stack.append((w, True))
            stack.extend((c, False) for c in regular if c not in index)
            continue
        var = slugs_name(bdd.var_at_level(level))
        index[w] = len(entries)
        entries.append(f"| & {var} {ref(high)} & ! {var} {ref(low)}")
    top = f"? {index[root]}"
    entries.append(f"! {top}" if u.negated else top)
    return f"$ {len(entries)} " + " ".join(entries)


def _state_bits(space: game.Space) -> list[str]:
    bits = [b for b in space.all_bits([game.F, game.X, game.Y])]
    return sorted(bits, key=space.bdd.level_of_var)


def slugsin(mission: Mission, dfts: Dfts) -> str:
    """The slugsin text of the mission's game on `dfts` (the QP-pruned DFTS)."""
    g = game.build(mission, dfts)
    space, clauses = g.space, g.clauses
    comp = clauses.compiler
    inputs = sorted(space.all_bits(space.inputs), key=space.bdd.level_of_var)
    env_init = clauses.input_types
    for k, inp in enumerate(mission.inputs):
        if inp.initial is not None:
            var = space.inputs[k]
            env_init &= game.eq_const(space, var, inp.domain.index(inp.initial)) \
                if not inp.is_bool else (space.bdd.var(var) if inp.initial else
                                         ~space.bdd.var(var))
    f0 = mission.formation_names.index(mission.start.formation)
    starts = space.false
    for c, r in mission.start.cells:
        starts |= space.bdd.cube(space.assignment({game.F: f0, game.X: c, game.Y: r}))
    sys_init = starts & g.valid & comp.clauses(
        c.body for c in mission.assumptions if c.kind is ClauseKind.INIT)
    sections = {
        "INPUT": [slugs_name(b) for b in inputs],
        "OUTPUT": [slugs_name(b) for b in _state_bits(space)],
        "ENV_INIT": [formula(space, env_init)],
        "SYS_INIT": [formula(space, sys_init)],
        "ENV_TRANS": [formula(space, clauses.env_safety)],
        "SYS_TRANS": [formula(space, g.dfts_rel & clauses.sys_safety)],
        "ENV_LIVENESS": [formula(space, j) for j in clauses.env_goals],
        "SYS_LIVENESS": [formula(space, u) for u in clauses.sys_goals],
    }
    out = []
    for name, lines in sections.items():
        out.append(f"[{name}]")
        out.extend(lines)
        out.append("")
    return "\n".join(out)
