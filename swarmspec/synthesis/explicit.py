"""The GR(1) game over explicit positions (DFTS state, input valuation), with numpy.

It computes the fixpoint layers: for goal j, Y_j^0 = (G_j & cpre Z) | cpre(false),
Y_j^{r+1} = Y_j^0 | cpre(Y_j^r) (with environment liveness, the X layers of the
classic construction are added per layer). With the bdd back end the explicit
winning set must equal the BDD game's on existing states: this is checked on every run,
so the two encodings cross-check each other. Strategy extraction (`extract.py`)
reads the layers.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from swarmspec import formula as fm
from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction.dfts import DIRECTIONS, Dfts
from swarmspec.controller.program import State
from swarmspec.mission import Cell, Clause, ClauseKind, Mission

if TYPE_CHECKING:  # the BDD side is imported where an explicit solution is read as BDDs
    from swarmspec.synthesis.bdd import Node
    from swarmspec.synthesis.bdd_game import Space

INF = np.iinfo(np.int32).max
"""Rank of a position outside an attractor."""

Leaf = Callable[[fm.Atom | fm.Compare, bool], np.ndarray]
_ARRAYS: fm.Algebra[np.ndarray] = fm.bitwise(np.array, np.equal)


def evaluate(f: fm.Formula, leaf: Leaf, primed: bool = False) -> np.ndarray:
    """Evaluate a formula over numpy arrays; `leaf(atom, primed)` gives each atom."""
    return np.asarray(fm.fold(f, leaf, _ARRAYS, primed))


class ExplicitGame:
    """The game over positions p = s * V + v (DFTS state s, input valuation v)."""

    def __init__(self, mission: Mission, dfts: Dfts):
        self.mission, self.dfts = mission, dfts
        fs, cs, rs = np.nonzero(dfts.exists)
        self.st_f, self.st_c, self.st_r = fs, cs, rs
        self.S = len(fs)
        self.index = np.full(dfts.exists.shape, -1, dtype=np.int64)
        self.index[fs, cs, rs] = np.arange(self.S)
        self.valuations = list(itertools.product(*(i.domain for i in mission.inputs)))
        self.V = len(self.valuations)
        self.P = self.S * self.V
        self._region_cache: dict[str, np.ndarray] = {}
        self._build_edges()
        env = self.clause_mask(mission.assumptions, ClauseKind.SAFETY, self._env_leaf)
        self.env_ok = np.broadcast_to(env, (self.S, self.V, self.V)).reshape(self.P, self.V)
        self.admissible = self.env_ok.sum(axis=1)
        self.select_guarantees(range(len(mission.guarantees)))

    # -- structure
    def _build_edges(self) -> None:
        d = self.dfts
        src, dst, order = [np.arange(self.S)], [np.arange(self.S)], [np.zeros(self.S, np.int64)]
        for kind, f, k, cells in d.edge_kinds():  # (a switch f -> f is never an edge)
            cs, rs = np.nonzero(cells)
            g, dx, dy = d.edge_target(kind, f, k)
            src.append(self.index[f, cs, rs])
            dst.append(self.index[g, cs + dx, rs + dy])
            code = 1 + k if kind == "moves" else 1 + len(DIRECTIONS) + k
            order.append(np.full(len(cs), code, np.int64))
        self.e_src = np.concatenate(src)
        self.e_dst = np.concatenate(dst)
        self.e_order = np.concatenate(order)
        assert (self.e_src >= 0).all() and (self.e_dst >= 0).all()

    def region_mask(self, name: str) -> np.ndarray:
        """Bool over states: the state's cell is in region `name`."""
        if name not in self._region_cache:
            table = dfts_mod.region_table(self.mission, name)
            self._region_cache[name] = table[self.st_c, self.st_r]
        return self._region_cache[name]

    def state_atom(self, atom: fm.Atom | fm.Compare, states: np.ndarray) -> np.ndarray:
        if isinstance(atom, fm.Atom) and atom.kind == "region":
            return np.asarray(self.region_mask(atom.name)[states])
        assert isinstance(atom, fm.Atom) and atom.kind == "formation"
        return np.asarray(self.st_f[states] == self.mission.formation_names.index(atom.name))

    def input_atom(self, atom: fm.Atom | fm.Compare) -> np.ndarray:
        """Bool over valuations."""
        k = next(i for i, inp in enumerate(self.mission.inputs) if inp.name == atom.name)
        values = np.array([v[k] for v in self.valuations], dtype=object)
        if isinstance(atom, fm.Compare):
            eq = values == atom.value
            return np.asarray(eq if atom.op == "==" else ~eq, dtype=bool)
        return np.asarray(values == True, dtype=bool)  # noqa: E712

    @staticmethod
    def _is_input(atom: fm.Atom | fm.Compare) -> bool:
        return isinstance(atom, fm.Compare) or atom.kind == "input"

    def _env_leaf(self, atom: fm.Atom | fm.Compare, primed: bool) -> np.ndarray:
        """Shape (S, V, V'): current state, current and next valuation."""
        if self._is_input(atom):
            a = self.input_atom(atom)
            return a[None, None, :] if primed else a[None, :, None]
        if primed:
            raise ValueError("an assumption may apply `next` to inputs only")
        return self.state_atom(atom, np.arange(self.S))[:, None, None]

    def _sys_leaf(self, atom: fm.Atom | fm.Compare, primed: bool) -> np.ndarray:
        """Shape (E, V, V'): along every DFTS edge."""
        if self._is_input(atom):
            a = self.input_atom(atom)
            return a[None, None, :] if primed else a[None, :, None]
        return self.state_atom(atom, self.e_dst if primed else self.e_src)[:, None, None]

    def _state_leaf(self, atom: fm.Atom | fm.Compare, primed: bool) -> np.ndarray:
        """Shape (S, V)."""
        if self._is_input(atom):
            return self.input_atom(atom)[None, :]
        return self.state_atom(atom, np.arange(self.S))[:, None]

    def clause_mask(self, clauses: Sequence[Clause], kind: ClauseKind, leaf: Leaf
                    ) -> np.ndarray:
        out = np.array(True)
        for clause in clauses:
            if clause.kind is kind:
                out = out & evaluate(clause.body, leaf)
        return out

    def state_mask(self, f: fm.Formula) -> np.ndarray:
        """Bool over positions (P,) for a state formula."""
        m = np.broadcast_to(evaluate(f, self._state_leaf), (self.S, self.V))
        return np.ascontiguousarray(m).reshape(self.P)

    def select_guarantees(self, chosen: Sequence[int]) -> None:
        """(Re)build the system moves for a subset of the guarantees."""
        self.chosen = list(chosen)
        clauses = [self.mission.guarantees[i] for i in self.chosen]
        sys_ok = self.clause_mask(clauses, ClauseKind.SAFETY, self._sys_leaf)
        E = len(self.e_src)
        ok = np.broadcast_to(sys_ok, (E, self.V, self.V)) \
            & self.env_ok.reshape(self.S, self.V, self.V)[self.e_src]
        e, v, w = np.nonzero(ok)
        self.t_src = self.e_src[e] * self.V + v
        self.t_mid = self.t_src * self.V + w
        self.t_dst = self.e_dst[e] * self.V + w
        self.t_order = self.e_order[e]
        by_dst = np.argsort(self.t_dst, kind="stable")
        self._by_dst = by_dst
        self._dst_start = np.searchsorted(self.t_dst[by_dst], np.arange(self.P + 1))
        self.sys_goals = [self.state_mask(self.mission.guarantees[i].body) for i in self.chosen
                          if self.mission.guarantees[i].kind is ClauseKind.LIVENESS] \
            or [np.ones(self.P, dtype=bool)]
        self.env_goals = [self.state_mask(c.body) for c in self.mission.assumptions
                          if c.kind is ClauseKind.LIVENESS]

    # -- fixpoints
    def cpre(self, target: np.ndarray) -> np.ndarray:
        """Positions from which, for every admissible next valuation, the system can
        move into `target`."""
        good = np.zeros(self.P * self.V, dtype=bool)
        good[self.t_mid[target[self.t_dst]]] = True
        return np.asarray(np.all(good.reshape(self.P, self.V) | ~self.env_ok, axis=1))

    def attractor(self, seed: np.ndarray) -> np.ndarray:
        """Ranks of the least fixpoint Y = seed | cpre(Y) | cpre(false) (BFS with counters)."""
        rank = np.full(self.P, INF, dtype=np.int32)
        start = seed | (self.admissible == 0)
        rank[start] = 0
        count = self.admissible.copy()
        mid_done = np.zeros(self.P * self.V, dtype=bool)
        frontier = np.flatnonzero(start)
        r = 0
        while len(frontier):
            r += 1
            lo, hi = self._dst_start[frontier], self._dst_start[frontier + 1]
            lengths = hi - lo
            if lengths.sum() == 0:
                break
            offsets = np.repeat(lo - np.concatenate(([0], np.cumsum(lengths)[:-1])), lengths)
            tri = self._by_dst[np.arange(lengths.sum()) + offsets]
            mids = self.t_mid[tri]
            mids = np.unique(mids[~mid_done[mids]])
            mid_done[mids] = True
            count -= np.bincount(mids // self.V, minlength=self.P).astype(count.dtype)
            new = (count == 0) & (rank == INF)
            rank[new] = r
            frontier = np.flatnonzero(new)
        return rank

    def layers(self, seed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rank, xmask): ranks of Y = lfp Y. OR_i gfp X. seed | cpre Y | (!J_i & cpre X),
        and for each position the env-liveness indices i whose X layer contains it."""
        if not self.env_goals:
            rank = self.attractor(seed)
            return rank, np.zeros(self.P, dtype=np.int64)
        rank = np.full(self.P, INF, dtype=np.int32)
        xmask = np.zeros(self.P, dtype=np.int64)
        y = np.zeros(self.P, dtype=bool)
        r = 0
        while True:
            unless = seed | self.cpre(y)
            new_y = y.copy()
            xs = []
            for goal in self.env_goals:
                x = np.ones(self.P, dtype=bool)
                while True:
                    nx = unless | (~goal & self.cpre(x))
                    if (nx == x).all():
                        break
                    x = nx
                xs.append(x)
                new_y |= x
            fresh = new_y & ~y
            if not fresh.any():
                return rank, xmask
            rank[fresh] = r
            for i, x in enumerate(xs):
                xmask[fresh & x] |= 1 << i
            y = new_y
            r += 1

    def solve(self) -> tuple[np.ndarray, list[tuple[np.ndarray, np.ndarray]]]:
        """Winning positions Z and, per system goal, the layers at the fixpoint."""
        z = np.ones(self.P, dtype=bool)
        while True:
            cz = self.cpre(z)
            new_z = z.copy()
            per_goal = []
            for goal in self.sys_goals:
                rank, xmask = self.layers(goal & cz)
                per_goal.append((rank, xmask))
                new_z &= rank < INF
            if (new_z == z).all():
                return z, per_goal
            z = new_z

    # -- positions
    def position(self, cell: Cell, formation: str, valuation: int) -> int:
        f = self.mission.formation_names.index(formation)
        return int(self.index[f, cell[0], cell[1]]) * self.V + valuation

    def positions(self) -> int:
        """What the explicit game costs: its triples (position, next valuation)."""
        return self.P * self.V

    def state_of(self, p: int) -> State:
        s = p // self.V
        return ((int(self.st_c[s]), int(self.st_r[s])),
                self.mission.formation_names[int(self.st_f[s])])


class ExplicitSolution:
    """The explicit engine's answer read per state as BDDs over the input bits, the form
    strategy extraction and the start checks read from either engine."""

    def __init__(self, eg: ExplicitGame, z: np.ndarray,
                 per_goal: list[tuple[np.ndarray, np.ndarray]], space: Space) -> None:
        from swarmspec.synthesis.bdd_game import bitmap_bdd

        self.eg, self.z, self.per_goal, self.space = eg, z, per_goal, space
        self.shape = tuple(len(i.domain) for i in eg.mission.inputs)
        self._bitmap = bitmap_bdd

    def _inputs(self, mask: np.ndarray) -> Node:
        return self._bitmap(self.space, mask.reshape(self.shape), self.space.inputs)

    def _rows(self, state: tuple[int, int, int]) -> slice:
        s = int(self.eg.index[state])
        return slice(s * self.eg.V, (s + 1) * self.eg.V)

    def winning(self, state: tuple[int, int, int]) -> Node:
        return self._inputs(self.z[self._rows(state)])

    def ranks(self, goal: int, state: tuple[int, int, int]) -> list[tuple[int, int, Node]]:
        rank, xmask = self.per_goal[goal]
        rows = self._rows(state)
        r, m = rank[rows], xmask[rows]
        classes = sorted({(int(a), int(b)) for a, b in zip(r, m, strict=True) if a < INF})
        return [(a, b, self._inputs((r == a) & (m == b))) for a, b in classes]
