"""The GR(1) game of a mission, as BDDs in one CUDD manager (dd.cudd).

Variables (internal names, so no user identifier can clash with anything):
`_x`, `_y` (the swarm's cell) and `_f` (formation index) belong to the
system; input k is `_ik` (a bool, or an integer index into its enum domain)
and belongs to the environment. Integers are unsigned bit vectors with
omega's bit names (`_x_0` is the least significant bit, `_x_0'` its next
copy), so a game can be handed to omega for comparison (tests do). Current
and next bits are interleaved; inputs sit on top, then the formation, then
the cell bits most-significant first with x and y interleaved (a quadtree
order, which keeps maps of rooms and corridors small). The order is fixed:
dynamic reordering is off (it made no difference where measured, and a
fixed order keeps every run's BDDs, and so its strategy, identical).

The DFTS is not written as a formula: per formation, the set of cells where
the state exists, and per move direction / switch the set of cells where the
transition exists, are turned into BDDs directly from the boolean arrays of
`dfts.py` (`bitmap_bdd`, bottom-up, one `ite` per distinct node), then joined
with tiny relations such as `_x' = _x + 1` built from bits.

Semantics (Mealy, see docs/semantics.md): from each state the environment
picks the next inputs subject to its safety assumptions, then the system
picks the next abstract state knowing them; a play in which the environment
breaks a safety assumption is won by the system.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import NotRequired, TypedDict, cast

import numpy as np

from swarmspec import formula as fm
from swarmspec.abstraction.dfts import DIRECTIONS, Dfts, region_table
from swarmspec.mission import ClauseKind, Mission
from swarmspec.synthesis.bdd import Cudd, Manager, Node

X, Y, F = "_x", "_y", "_f"
CACHE_SLOTS = 1 << 14
"""Initial size of CUDD's computed table. CUDD grows it as its hit rate asks (to 2^21 at
512 x 512); a large start only costs its allocation (14 ms for 2^20) on small games."""


def input_var(k: int) -> str:
    return f"_i{k}"


def cudd() -> Cudd:
    """The `dd.cudd` module. `dd` imports networkx for an optional graph export only; it
    is kept from doing so (about 0.1-0.3 s of every `check`) unless networkx is already
    loaded, and any later `import networkx` works as usual."""
    if "dd.cudd" in sys.modules:
        # dd.cudd is compiled and unannotated: the module is typed here, once (`bdd.py`)
        return cast(Cudd, sys.modules["dd.cudd"])
    block = "networkx" not in sys.modules
    if block:
        sys.modules["networkx"] = None  # type: ignore[assignment]  # None blocks the import
    try:
        import dd.cudd
    finally:
        if block:
            del sys.modules["networkx"]
    return cast(Cudd, dd.cudd)


def _width(top: int) -> int:
    return max(1, top.bit_length())


class VarInfo(TypedDict):
    """A declared variable: a bool, or an unsigned integer 0..top with its bits."""

    type: str
    """'bool' or 'int'."""
    dom: NotRequired[tuple[int, int]]
    bitnames: NotRequired[list[str]]
    """Least significant first (omega's names)."""


class Space:
    """A CUDD manager with the game's variables declared in the game's order.

    `vars[name]` is `{"type": "bool"}` or `{"type": "int", "dom": (0, top),
    "bitnames": [least significant first]}` for every variable and its primed copy.
    """

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.bdd: Manager = cudd().BDD(initial_cache_size=CACHE_SLOTS)
        self.bdd.configure(reordering=False)
        self.vars: dict[str, VarInfo] = {}
        self._states: dict[tuple[int, int, int, bool], dict[str, bool]] = {}
        grid = mission.grid
        self.inputs = [input_var(k) for k in range(len(mission.inputs))]
        inputs: list[str] = []
        for k, inp in enumerate(mission.inputs):
            top = None if inp.is_bool else len(inp.domain) - 1
            inputs += self._declare(self.inputs[k], top)
        order = self._declare(F, len(mission.formations) - 1)
        xs = self._declare(X, grid.columns - 1)
        ys = self._declare(Y, grid.rows - 1)
        order = inputs + order + _interleave_cells(xs, ys)
        self.bdd.declare(*order)
        self.true: Node = self.bdd.true
        self.false: Node = self.bdd.false

    def _declare(self, name: str, top: int | None) -> list[str]:
        """Declare `name` and `name'` (bool if `top` is None, else 0..top); their bits in
        order, most significant first, current and next interleaved."""
        if top is None:
            self.vars[name] = self.vars[name + "'"] = {"type": "bool"}
            return [name, name + "'"]
        width = _width(top)
        out = []
        for p in ("", "'"):
            self.vars[name + p] = {"type": "int", "dom": (0, top),
                                   "bitnames": [f"{name}_{w}{p}" for w in range(width)]}
        for w in reversed(range(width)):
            out += [f"{name}_{w}", f"{name}_{w}'"]
        return out

    def bits(self, var: str) -> list[str]:
        """Bit names of a variable, least significant first."""
        info = self.vars[var]
        return [var] if info["type"] == "bool" else list(info["bitnames"])

    def all_bits(self, variables: Iterable[str]) -> list[str]:
        return [b for v in variables for b in self.bits(v)]

    def state_bits(self, f: int, c: int, r: int, primed: bool = False) -> dict[str, bool]:
        """The bit assignment of state (formation f, column c, row r), or of its next copy."""
        key = (f, c, r, primed)
        if key not in self._states:
            p = "'" if primed else ""
            self._states[key] = self.assignment({F + p: f, X + p: c, Y + p: r})
        return self._states[key]

    def assignment(self, values: dict[str, int | bool]) -> dict[str, bool]:
        """Bit assignment for integer/bool values of declared variables."""
        out: dict[str, bool] = {}
        for var, value in values.items():
            for w, name in enumerate(self.bits(var)):
                out[name] = bool((int(value) >> w) & 1)
        return out


def _interleave_cells(xs: list[str], ys: list[str]) -> list[str]:
    """x and y cell bits (each as pairs current, next, most significant first) interleaved,
    aligned at the least significant bit (the shorter variable is padded at the top)."""
    px = [xs[i:i + 2] for i in range(0, len(xs), 2)]
    py = [ys[i:i + 2] for i in range(0, len(ys), 2)]
    width = max(len(px), len(py))
    order: list[str] = []
    for level in range(width):
        i, j = level - (width - len(px)), level - (width - len(py))
        if i >= 0:
            order += px[i]
        if j >= 0:
            order += py[j]
    return order


def bitmap_bdd(space: Space, table: np.ndarray, variables: Sequence[str]) -> Node:
    """The BDD of a boolean table indexed by the values of unsigned-int/bool `variables`.

    `table[v0, v1, ...]` is the value for `variables[0] = v0`, ...; values
    beyond a table dimension (unused bit patterns) are false. Built bottom-up
    in the manager's (fixed) variable order.
    """
    bdd = space.bdd
    # (bit name, variable position, bit weight) for every bit involved
    bits: list[tuple[str, int, int]] = []
    for pos, var in enumerate(variables):
        bits += [(name, pos, w) for w, name in enumerate(space.bits(var))]
    bits.sort(key=lambda b: bdd.level_of_var(b[0]))
    n = len(bits)
    # full table over all bit patterns, index bit n-1-k = bits[k] (top = most significant)
    index = np.zeros(table.shape, dtype=np.int64)
    grids = np.indices(table.shape)
    for k, (_, pos, w) in enumerate(bits):
        index |= ((grids[pos] >> w) & 1).astype(np.int64) << (n - 1 - k)
    full = np.zeros(1 << n, dtype=np.int64)
    full[index.ravel()] = table.ravel().astype(np.int64)
    nodes: list[Node] = [bdd.false, bdd.true]
    ids = full
    ite = bdd.ite
    for k in range(n - 1, -1, -1):
        bit = bdd.var(bits[k][0])
        pairs = ids.reshape(-1, 2)
        key = pairs[:, 0] * (len(nodes) + 1) + pairs[:, 1]
        _, first, inverse = np.unique(key, return_index=True, return_inverse=True)
        made = []
        for a, b in zip(pairs[first, 0].tolist(), pairs[first, 1].tolist(), strict=True):
            if a == b:
                made.append(a)
            else:
                nodes.append(ite(bit, nodes[b], nodes[a]))
                made.append(len(nodes) - 1)
        ids = np.asarray(made, dtype=np.int64)[inverse.ravel()]
    return nodes[int(ids[0])]


# ---------------------------------------------------- small relations, from bits

def eq_const(space: Space, var: str, value: int) -> Node:
    """`var = value` for an unsigned integer variable."""
    bits = space.bits(var)
    if value < 0 or value >> len(bits):
        return space.false
    return space.bdd.cube({b: bool((value >> w) & 1) for w, b in enumerate(bits)})


def in_range(space: Space, var: str, top: int) -> Node:
    """`var \\in 0..top`."""
    u = space.false
    for k in range(top + 1):
        u |= eq_const(space, var, k)
    return u


def eq_vars(space: Space, a: str, b: str) -> Node:
    """`a = b` bit by bit (same width)."""
    u = space.true
    for x, y in zip(space.bits(a), space.bits(b), strict=True):
        u &= space.bdd.var(x).equiv(space.bdd.var(y))
    return u


def plus_one(space: Space, a: str, b: str) -> Node:
    """`b = a + 1` (no wrap-around): the lowest k bits of a are 1 and of b are 0,
    bit k is 0 in a and 1 in b, higher bits equal."""
    bdd = space.bdd
    xs, ys = space.bits(a), space.bits(b)
    u = space.false
    for k in range(len(xs)):
        term = ~bdd.var(xs[k]) & bdd.var(ys[k])
        for i in range(k):
            term &= bdd.var(xs[i]) & ~bdd.var(ys[i])
        for i in range(k + 1, len(xs)):
            term &= bdd.var(xs[i]).equiv(bdd.var(ys[i]))
        u |= term
    return u


class Compiler:
    """Formula -> BDD over the game's variables (regions from bitmaps, cached)."""

    def __init__(self, space: Space):
        self.space = space
        self.mission = space.mission
        self._regions: dict[tuple[str, bool], Node] = {}
        self._inputs = {inp.name: k for k, inp in enumerate(self.mission.inputs)}
        self.algebra: fm.Algebra[Node] = fm.bitwise(lambda v: space.true if v else space.false,
                                                    lambda a, b: a.equiv(b))

    def region(self, name: str, primed: bool) -> Node:
        key = (name, primed)
        if key not in self._regions:
            table = region_table(self.mission, name)
            p = "'" if primed else ""
            self._regions[key] = bitmap_bdd(self.space, table, [X + p, Y + p])
        return self._regions[key]

    def compile(self, f: fm.Formula, primed: bool = False) -> Node:
        """The BDD of a state or safety formula (primed atoms under `next`)."""
        return fm.fold(f, self.atom, self.algebra, primed)

    def clauses(self, clauses: Iterable[fm.Formula]) -> Node:
        u = self.space.true
        for body in clauses:
            u &= self.compile(body)
        return u

    def atom(self, f: fm.Atom | fm.Compare, primed: bool) -> Node:
        p = "'" if primed else ""
        if isinstance(f, fm.Compare):
            k = self._inputs[f.name]
            value = self.mission.inputs[k].domain.index(f.value)
            u = eq_const(self.space, input_var(k) + p, value)
            return u if f.op == "==" else ~u
        if f.kind == "region":
            return self.region(f.name, primed)
        if f.kind == "formation":
            return eq_const(self.space, F + p, self.mission.formation_names.index(f.name))
        if f.kind == "input":
            return self.space.bdd.var(input_var(self._inputs[f.name]) + p)
        raise ValueError(f"unresolved atom '{f.name}'")


def dfts_relation(space: Space, dfts: Dfts) -> tuple[Node, Node]:
    """(transition relation, set of existing states) of the DFTS as BDDs."""
    rel, valid = space.false, space.false
    same_cell = eq_vars(space, X, X + "'") & eq_vars(space, Y, Y + "'")
    shifts = []

    def term(v: str, d: int) -> Node:
        if d == 0:
            return eq_vars(space, v, v + "'")
        return plus_one(space, v, v + "'") if d > 0 else plus_one(space, v + "'", v)

    for _, (dx, dy) in DIRECTIONS:
        shifts.append(term(X, dx) & term(Y, dy))
    n = len(dfts.formations)
    for f in range(n):
        here = eq_const(space, F, f)
        keep = here & eq_const(space, F + "'", f)
        exists = bitmap_bdd(space, dfts.exists[f], [X, Y])
        valid |= here & exists
        rel |= keep & same_cell & exists
        for d in range(len(DIRECTIONS)):
            if dfts.moves[f, d].any():
                rel |= keep & shifts[d] & bitmap_bdd(space, dfts.moves[f, d], [X, Y])
        for g in range(n):
            if dfts.switches[f, g].any():
                rel |= (here & eq_const(space, F + "'", g) & same_cell
                        & bitmap_bdd(space, dfts.switches[f, g], [X, Y]))
    return rel, valid


@dataclass
class Formulas:
    """The mission's clauses as BDDs: what both engines and strategy extraction read."""

    space: Space
    compiler: Compiler
    env_safety: Node
    """Safety assumptions and the next inputs' types: over (state, inputs, next inputs)."""
    sys_safety: Node
    """The chosen safety guarantees: over (state, inputs, next state, next inputs)."""
    sys_goals: list[Node]
    """One BDD per chosen liveness guarantee (`true` if there is none)."""
    env_goals: list[Node]
    init_inputs: Node
    """Initial inputs: the declared values and the initial assumptions (over the state too)."""
    input_types: Node
    """Current inputs within their domains."""
    chosen: list[int] = field(default_factory=list)
    """Indices into mission.guarantees of the guarantees in the game."""


def formulas(space: Space, guarantees: Sequence[int] | None = None,
             compiler: Compiler | None = None,
             assumptions: Sequence[int] | None = None) -> Formulas:
    """Compile the clauses; `guarantees` and `assumptions` select subsets (indices into
    mission.guarantees and mission.assumptions; the inputs' declared initial values and
    domains always hold)."""
    mission = space.mission
    comp = compiler or Compiler(space)
    types_now, types_next = space.true, space.true
    init = space.true
    for k, inp in enumerate(mission.inputs):
        var = input_var(k)
        if not inp.is_bool:
            top = len(inp.domain) - 1
            types_now &= in_range(space, var, top)
            types_next &= in_range(space, var + "'", top)
        if inp.initial is not None:
            init &= (eq_const(space, var, inp.domain.index(inp.initial)) if not inp.is_bool
                     else (space.bdd.var(var) if inp.initial else ~space.bdd.var(var)))
    assume = [mission.assumptions[i] for i in (range(len(mission.assumptions))
                                                if assumptions is None else assumptions)]
    chosen = list(range(len(mission.guarantees)) if guarantees is None else guarantees)
    clauses = [mission.guarantees[i] for i in chosen]
    init &= comp.clauses(c.body for c in assume if c.kind is ClauseKind.INIT) & types_now
    return Formulas(
        space, comp,
        env_safety=comp.clauses(c.body for c in assume if c.kind is ClauseKind.SAFETY)
        & types_next,
        sys_safety=comp.clauses(c.body for c in clauses if c.kind is ClauseKind.SAFETY),
        sys_goals=[comp.compile(c.body) for c in clauses if c.kind is ClauseKind.LIVENESS]
        or [space.true],
        env_goals=[comp.compile(c.body) for c in assume if c.kind is ClauseKind.LIVENESS],
        init_inputs=init, input_types=types_now, chosen=chosen)


@dataclass
class Game:
    """The symbolic game: the DFTS relation and the compiled clauses."""

    mission: Mission
    dfts: Dfts
    space: Space
    dfts_rel: Node
    valid: Node
    """Existing states with inputs in their domains."""
    clauses: Formulas

    @property
    def bdd(self) -> Manager:
        return self.space.bdd


def build(mission: Mission, dfts: Dfts, guarantees: Sequence[int] | None = None,
          space: Space | None = None) -> Game:
    """Compile the game; `guarantees` selects a subset (indices into mission.guarantees)."""
    space = space or Space(mission)
    rel, valid = dfts_relation(space, dfts)
    clauses = formulas(space, guarantees)
    return Game(mission, dfts, space, rel, valid & clauses.input_types, clauses)


def holds(space: Space, u: Node, values: dict[str, int | bool]) -> bool:
    """Whether the BDD `u` is true at a full assignment of the variables in its support."""
    r = space.bdd.let(space.assignment(values), u)
    return bool(r == space.bdd.true)
