"""Synthesis: verdicts on every spec, culprits, determinism, verified strategies."""

from __future__ import annotations

import dataclasses
import glob
import math
import os
from collections.abc import Callable

import pytest
from missions import GATE_MAP, random_missions
from strategy_verifier import verify, verify_walks

from swarmspec import synthesis as synth
from swarmspec.abstraction.dfts import build as build_dfts
from swarmspec.controller.program import NOT_ADMISSIBLE, choice_index, choice_ref
from swarmspec.controller.program import State as AbstractState
from swarmspec.formula import Value
from swarmspec.frontend import load, load_text
from swarmspec.mission import Cell, Mission
from swarmspec.synthesis.strategy import Strategy

# Expected verdicts for files in specs/ (default: realizable); specs/unrealizable/* are not.
EXPECTED: dict[str, bool] = {}

SPECS = sorted(glob.glob("specs/*.swarm"))
UNREALIZABLE = sorted(glob.glob("specs/unrealizable/*.swarm"))


def _mission(path: str) -> Mission:
    result = load(path)
    assert result.ok, [d.message for d in result.diagnostics]
    assert result.mission is not None
    return result.mission


def expected(path: str) -> bool:
    if os.path.dirname(path).endswith("unrealizable"):
        return False
    return EXPECTED.get(os.path.basename(path), True)


@pytest.mark.slow  # synthesis of many missions
@pytest.mark.parametrize("path", SPECS + UNREALIZABLE)
def test_verdict_and_strategy(path: str) -> None:
    m = _mission(path)
    res = synth.synthesize(m)
    assert res.realizable == expected(path), res.explanation
    if res.realizable:
        assert res.strategy is not None
        if math.prod(len(i.domain) for i in m.inputs) <= 64:
            assert verify(m, res.strategy) == []
        else:  # too many valuations to list: sampled runs
            assert verify_walks(m, res.strategy) == []
    else:
        assert res.explanation is not None and res.explanation.message


@pytest.mark.parametrize("name, culprit", [
    ("walled_goal", "always eventually goal"),
    ("forbidden_formation", "always eventually (goal & triangle)"),
    ("battery_drain", "always eventually (goal & battery)"),
])
def test_culprit_is_named(name: str, culprit: str) -> None:
    res = synth.synthesize(_mission(f"specs/unrealizable/{name}.swarm"))
    assert not res.realizable
    assert res.explanation is not None
    assert res.explanation.kind == "liveness"
    assert [c.text for c in res.explanation.core] == [culprit]


def test_safety_violation_is_reported() -> None:
    text = open("specs/unrealizable/battery_drain.swarm").read().replace(
        "guarantee always eventually (goal & battery)",
        "guarantee always (!battery -> next home)").replace("start home vertical",
                                                            "start (3,0) vertical")
    m = load_text(text, "drain_safety.swarm").mission
    assert m is not None
    res = synth.synthesize(m)
    assert not res.realizable
    assert res.explanation is not None
    assert res.explanation.kind == "safety"
    assert [c.text for c in res.explanation.core] == ["always (!battery -> next home)"]


def test_missing_start_state_is_explained() -> None:
    # the front end rejects this start already; synthesis must explain it too
    m = _mission("specs/paper_case.swarm")
    m = dataclasses.replace(m, start=dataclasses.replace(m.start, cells=((1, 0),)))
    res = synth.synthesize(m)
    assert not res.realizable
    assert res.explanation is not None
    assert res.explanation.kind == "start-missing"
    assert "the start state (1,0) vertical is not in the transition system: robot 2's disc " \
        "at (1.50, 1.00) overlaps obstacle cell (1,1)" == res.explanation.message
    m = _mission("specs/corridor_shaft.swarm")
    m = dataclasses.replace(m, start=dataclasses.replace(m.start, cells=((1, 0),)))
    res = synth.synthesize(m)
    assert res.explanation is not None
    assert res.explanation.kind == "start-missing"
    assert "only horizon may be used in 'corridor'" in res.explanation.message


def test_every_start_cell_must_win() -> None:
    text = open("specs/paper_case.swarm").read()
    text = text.replace("swarm\n", "region starts = cells (0,0) (4,4)\n\nswarm\n", 1)
    m = load_text(text.replace("start home vertical", "start starts horizon"), "s.swarm").mission
    assert m is not None
    ok = synth.synthesize(m)
    assert ok.realizable
    assert ok.strategy is not None
    assert sorted(c for c, _ in ok.strategy.initial) == [(0, 0), (4, 4)]


def test_deterministic() -> None:
    m = _mission("specs/paper_case.swarm")
    a, b = synth.synthesize(m), synth.synthesize(m)
    assert a.strategy == b.strategy
    assert synth.synthesize(m, backend="explicit").strategy == a.strategy


@pytest.mark.slow  # synthesis of whole missions
def test_paper_strategy_shape() -> None:
    m = _mission("specs/contract_example.swarm")
    s = synth.synthesize(m).strategy
    assert s is not None
    assert s.initial == (((0, 0), 0),)
    assert s.initial_node((0, 0), (1,)) == 0 and s.initial_node((0, 0), (0,)) is None
    assert s.outputs[0] == ((0, 0), "vertical")
    assert s.size == 21


@pytest.mark.slow  # every back end on random missions, verified
def test_random_missions_verified_and_backends_agree() -> None:
    realizable = 0
    for seed, m in random_missions(60):
        res = synth.synthesize(m)  # bdd, cross-checked against the explicit game
        assert res.realizable == synth.synthesize(m, backend="explicit").realizable, seed
        if res.realizable:
            realizable += 1
            assert res.strategy is not None, seed
            assert verify(m, res.strategy) == [], seed
    assert 10 <= realizable <= 50


GATE = GATE_MAP.replace("input mode : {calm, busy, alarm}\n", "") + """assume always eventually open
guarantee always (next gate -> next open)
guarantee always eventually goal
guarantee always eventually home
"""


def gate_mission(with_fairness: bool = True) -> Mission:
    text = GATE if with_fairness else GATE.replace("assume always eventually open\n", "")
    result = load_text(text, "gate.swarm")
    assert result.ok, result.diagnostics
    assert result.mission is not None
    return result.mission


def test_environment_liveness_makes_waiting_winning() -> None:
    m = gate_mission()
    res = synth.synthesize(m)
    assert res.realizable
    assert res.strategy is not None
    assert verify(m, res.strategy) == []
    # somewhere the strategy waits next to the gate while it is closed
    s = res.strategy
    closed = (0,)
    waits = [n for n in range(s.size) if s.outputs[n][0] in ((1, 1), (3, 1))
             and any(s.next_node(n, e, closed) >= 0
                     and s.outputs[s.next_node(n, e, closed)] == s.outputs[n]
                     for e in ((0,), (1,)))]
    assert waits


def test_without_environment_liveness_the_gate_may_stay_shut() -> None:
    res = synth.synthesize(gate_mission(with_fairness=False))
    assert not res.realizable
    assert res.explanation is not None
    assert res.explanation.kind == "liveness"
    assert [c.text for c in res.explanation.core] == ["always (next gate -> next open)",
                                                      "always eventually goal"]


def _redirect(s: Strategy, node: int, target: int) -> Strategy:
    """`s` with node's move diagram copied, every node it leads to replaced by `target`."""
    choices = list(s.choices)

    def copy(ref: int) -> int:
        if ref >= 0:
            return target
        index = choice_index(ref)
        if index is None:  # NOT_ADMISSIBLE
            return ref
        k, when, children = s.choices[index]
        choices.append((k, when, tuple(copy(c) for c in children)))
        return choice_ref(len(choices) - 1)

    moves = list(s.moves)
    moves[node] = copy(s.moves[node])
    return dataclasses.replace(s, moves=tuple(moves), choices=tuple(choices))


def test_verifier_catches_broken_strategies() -> None:
    m = _mission("specs/paper_case.swarm")
    s = synth.synthesize(m).strategy
    assert s is not None
    # a teleport: node 0 jumps to a node far away
    far = next(n for n in range(s.size) if s.outputs[n][0] == (3, 3))
    assert any("not a DFTS edge" in p for p in verify(m, _redirect(s, 0, far)))
    # a lazy strategy: every node stays where it is
    lazy = s
    for n in range(s.size):
        lazy = _redirect(lazy, n, n)
    assert any("never visits" in p for p in verify(m, lazy))
    # a missing answer to an admissible input
    moves = (NOT_ADMISSIBLE, *s.moves[1:])
    assert any("no successor for admissible" in p
               for p in verify(m, dataclasses.replace(s, moves=moves)))


def test_unused_bool_inputs_do_not_grow_the_strategy() -> None:
    """Inputs stay symbolic: k inputs nothing reads are never tested, so the tables are
    those of the mission without them (and the explicit game, 2^2k times larger, is not
    built above its limit)."""
    text = open("specs/paper_case.swarm").read()
    paper = load_text(text, "p.swarm").mission
    assert paper is not None
    base = synth.synthesize(paper).strategy
    assert base is not None
    for k in (4, 8):
        extra = "".join(f"input unused_{i} : bool\n" for i in range(k))
        m = load_text(text.replace("input battery : bool = true\n",
                                   "input battery : bool = true\n" + extra), "p.swarm").mission
        assert m is not None, k
        res = synth.synthesize(m)
        assert res.strategy is not None
        assert (res.strategy.moves, res.strategy.choices) == (base.moves, base.choices), k
        assert res.strategy.outputs == base.outputs
        assert res.cross_check is not None and res.cross_check.startswith("skipped")


@pytest.mark.slow  # synthesis of many missions
def test_ten_bool_inputs_are_decided_by_the_bdd_path_alone() -> None:
    m = _mission("specs/paper_signals.swarm")
    res = synth.synthesize(m)
    assert res.realizable
    assert res.cross_check is not None
    assert res.cross_check.startswith("skipped: the explicit game would have "
                                      f"{44 * 4 ** 10} states")
    s = res.strategy
    assert s is not None
    assert s.size < 200 and len(s.choices) < 4000  # not nodes x 2^10 x 2^10
    assert verify_walks(m, s, walks=40, steps=300, seed=1) == []


@pytest.mark.slow  # synthesis of many missions
def test_both_engines_give_the_same_strategy_on_random_missions() -> None:
    """Extraction reads either engine's ranks: equal strategies mean equal layers."""
    for seed, m in random_missions(30):
        a = synth.synthesize(m, cross_check=False)
        b = synth.synthesize(m, backend="explicit")
        assert a.realizable == b.realizable, seed
        assert a.strategy == b.strategy, seed


def _blocked(m: Mission, cell: Cell) -> bool:
    return not m.grid.contains(cell) or cell in m.grid.obstacles


def _passages(m: Mission) -> tuple[set[Cell], set[Cell]]:
    """Free cells blocked above and below (horizontal passages), and free cells blocked
    left and right (columns), read off the map."""
    free = [(x, y) for x in range(m.grid.columns) for y in range(m.grid.rows)
            if not _blocked(m, (x, y))]
    across = {(x, y) for x, y in free if _blocked(m, (x, y - 1)) and _blocked(m, (x, y + 1))}
    up = {(x, y) for x, y in free if _blocked(m, (x - 1, y)) and _blocked(m, (x + 1, y))}
    return across, up


def _route(m: Mission, s: Strategy, values: dict[str, Value],
           until: Callable[[AbstractState], bool]) -> list[AbstractState]:
    """The strategy's abstract states from its start with the inputs held at `values`,
    up to the first state that satisfies `until` (no input ever changes)."""
    v = s.valuation(values)
    first = s.initial_node(m.start.cells[0], v)
    assert first is not None
    node = first
    route = [s.outputs[node]]
    while not until(route[-1]):
        node = s.next_node(node, v, v)
        assert node >= 0 and len(route) < 100, route
        route.append(s.outputs[node])
    return route


def _at_goal_in_triangle(m: Mission) -> Callable[[AbstractState], bool]:
    return lambda state: "goal" in m.regions_of(state[0]) and state[1] == "triangle"


@pytest.mark.parametrize("path", ["specs/paper_case.swarm", "specs/paper_case_strict.swarm"])
def test_paper_formations_fit_by_geometry(path: str) -> None:
    """On the authors' map, with no `only` rule, only horizon fits the horizontal passages
    (vertical and triangle are too tall), the triangle fits only beside the goal, and the
    strategy's route from home to the goal flies the passages in horizon."""
    m = _mission(path)
    assert m.only == ()
    across, up = _passages(m)
    assert across == {(1, 0), (2, 0), (3, 0), (1, 4)}
    assert up == {(0, 1), (0, 2), (0, 3), (4, 1)}
    dfts = build_dfts(m)
    for cell in across:
        assert [f for f in m.formation_names if dfts.has_state(cell, f)] == ["horizon"]
    assert {c for c, f in dfts.states() if f == "triangle"} == {(3, 2), (3, 3)}
    s = synth.synthesize(m).strategy
    assert s is not None
    route = _route(m, s, {"battery": True}, _at_goal_in_triangle(m))
    assert route[0] == ((0, 0), "vertical") and {c for c, _ in route} & across, route
    assert all(f == "horizon" for c, f in route if c in across), route


def test_paper_route_climbs_the_column_in_vertical() -> None:
    """The paper's narrative (Sec. IV, Fig. 1 (a)-(c)): from home the swarm climbs a column
    in vertical, turns right and passes the short horizontal passage in horizon, and takes
    the triangle at the goal. Horizon fits the columns too (it must, to fit home), so the
    vertical there is the synthesized strategy's choice, not the file's."""
    m = _mission("specs/paper_case.swarm")
    across, up = _passages(m)
    s = synth.synthesize(m).strategy
    assert s is not None
    route = _route(m, s, {"battery": True}, _at_goal_in_triangle(m))
    cells = [c for c, _ in route]
    assert {c for c in cells if c in up} and {c for c in cells if c in across}, route
    # every move into a column cell is flown in vertical (it may switch at the column's top)
    moves = [b for a, b in zip(route, route[1:], strict=False) if a[0] != b[0]]
    assert all(f == "vertical" for c, f in moves if c in up), route
    assert all(f == "horizon" for c, f in route if c in across), route
    assert route[-1] == ((3, 3), "triangle")
