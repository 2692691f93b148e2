"""The BDD game: bitmap construction, the DFTS relation, and swarmspec's fixpoint against
omega's Streett-game solver on the same BDDs."""

from __future__ import annotations

import itertools
from typing import Any

import numpy as np
import pytest
from missions import GATE_MAP, random_missions

from swarmspec.abstraction import dfts
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.synthesis import bdd_game as game
from swarmspec.synthesis import fixpoint


def paper() -> Mission:
    m = load("specs/paper_case.swarm").mission
    assert m is not None
    return m


def test_bitmap_bdd_matches_table() -> None:
    m = paper()
    space = game.Space(m)
    rng = np.random.default_rng(0)
    for _ in range(5):
        table = rng.random((5, 5)) < 0.4
        u = game.bitmap_bdd(space, table, [game.X, game.Y])
        for c, r in itertools.product(range(8), range(8)):
            expected = bool(c < 5 and r < 5 and table[c, r])
            assert game.holds(space, u, {game.X: c, game.Y: r}) == expected


def test_bitmap_bdd_over_mixed_variables() -> None:
    m = paper()
    space = game.Space(m)
    table = np.zeros((2, 3, 5, 5), dtype=bool)
    table[1, 2, 3, 4] = table[0, 0, 0, 0] = True
    u = game.bitmap_bdd(space, table, [game.input_var(0), game.F, game.X, game.Y])
    assert space.bdd.count(u, nvars=len(space.bdd.support(u))) >= 1
    assert game.holds(space, u, {"_i0": True, "_f": 2, "_x": 3, "_y": 4})
    assert game.holds(space, u, {"_i0": False, "_f": 0, "_x": 0, "_y": 0})
    assert not game.holds(space, u, {"_i0": True, "_f": 2, "_x": 3, "_y": 3})


def test_variable_order_interleaves_current_and_next_bits() -> None:
    space = game.Space(paper())
    order = sorted(space.bdd.vars, key=space.bdd.level_of_var)
    assert order[:2] == ["_i0", "_i0'"]
    for a, b in zip(order[::2], order[1::2], strict=True):
        assert b == a + "'"
    cells = [v for v in order[::2] if v[:2] in ("_x", "_y")]
    assert cells[:2] == ["_x_2", "_y_2"]  # most significant first, x and y interleaved


def test_dfts_relation_matches_edges() -> None:
    m = paper()
    d = dfts.build(m)
    g = game.build(m, d)
    rel = g.dfts_rel
    names = m.formation_names
    for state in d.states():
        succ = {nxt for _, nxt in d.successors(state)}
        (c, r), f = state
        for other in d.states():
            (c2, r2), f2 = other
            values = {"_x": c, "_y": r, "_f": names.index(f), "_x'": c2, "_y'": r2,
                      "_f'": names.index(f2)}
            assert game.holds(g.space, rel, values) == (other in succ), (state, other)


def omega_winning(g: game.Game) -> Any:  # a BDD node: dd and omega carry no annotations
    """omega's `solve_streett_game` on the same game, copied into an omega automaton."""
    from omega.games import gr1
    from omega.symbolic import temporal as trl

    m = g.mission
    aut = trl.Automaton()
    ints: dict[str, str | tuple[int, int]] = {
        game.X: (0, m.grid.columns - 1), game.Y: (0, m.grid.rows - 1),
        game.F: (0, len(m.formations) - 1)}
    for k, inp in enumerate(m.inputs):
        ints[game.input_var(k)] = "bool" if inp.is_bool else (0, len(inp.domain) - 1)
    aut.declare_variables(**ints)
    aut.varlist = {"env": list(g.space.inputs), "sys": [game.X, game.Y, game.F]}
    aut.prime_varlists()
    aut.moore, aut.plus_one, aut.qinit = False, False, r"\A \A"

    def copy(u: Any) -> Any:  # BDD nodes, as in swarmspec's bdd_game (dd has no types)
        return g.bdd.copy(u, aut.bdd)

    clauses = g.clauses
    aut.action["env"] = copy(clauses.env_safety)
    aut.action["sys"] = copy(g.dfts_rel & clauses.sys_safety)
    aut.init["env"] = aut.init["sys"] = aut.true
    aut.win["<>[]"] = [~copy(j) for j in clauses.env_goals] or [aut.false]
    aut.win["[]<>"] = [copy(u) for u in clauses.sys_goals]
    z, _, _ = gr1.solve_streett_game(aut)
    return aut.bdd.copy(z, g.bdd)


def _agrees_with_omega(m: Mission) -> bool:
    g = game.build(m, dfts.build(m))
    ours = fixpoint.solve(g).z & g.valid
    agrees: bool = ours == omega_winning(g) & g.valid
    return agrees


def test_paper_case_start_is_winning_and_omega_agrees() -> None:
    m = paper()
    g = game.build(m, dfts.build(m))
    solution = fixpoint.solve(g)
    assert len(solution.per_goal) == 2  # two liveness guarantees
    assert game.holds(g.space, solution.z, {"_x": 0, "_y": 0, "_f": 1, "_i0": True})
    assert solution.z & g.valid == omega_winning(g) & g.valid


GATE = GATE_MAP + """assume always eventually open
assume always (mode == alarm -> next mode != calm)
guarantee always (next gate -> next open)
guarantee always (mode == alarm -> !goal)
guarantee always eventually goal
guarantee always eventually home
"""


@pytest.mark.parametrize("text", [GATE, GATE.replace("assume always eventually open\n", "")])
def test_fixpoint_with_liveness_assumptions_and_enums_agrees_with_omega(text: str) -> None:
    m = load_text(text, "gate.swarm").mission
    assert m is not None
    assert _agrees_with_omega(m)


def test_fixpoint_agrees_with_omega_on_random_missions() -> None:
    for seed, m in random_missions(30):
        assert _agrees_with_omega(m), seed
