"""Synthesis: verdicts on every spec, culprits, determinism, verified strategies."""

from __future__ import annotations

import dataclasses
import glob
import math
import os

import pytest
from missions import random_missions
from strategy_verifier import verify, verify_walks

from swarmspec import synthesis as synth
from swarmspec.controller.program import NOT_ADMISSIBLE, choice_index, choice_ref
from swarmspec.frontend import load, load_text

# Expected verdicts for files in specs/ (default: realizable); specs/unrealizable/* are not.
EXPECTED: dict[str, bool] = {}

SPECS = sorted(glob.glob("specs/*.swarm"))
UNREALIZABLE = sorted(glob.glob("specs/unrealizable/*.swarm"))


def _mission(path):
    result = load(path)
    assert result.ok, [d.message for d in result.diagnostics]
    return result.mission


def expected(path: str) -> bool:
    if os.path.dirname(path).endswith("unrealizable"):
        return False
    return EXPECTED.get(os.path.basename(path), True)


@pytest.mark.parametrize("path", SPECS + UNREALIZABLE)
def test_verdict_and_strategy(path):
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
def test_culprit_is_named(name, culprit):
    res = synth.synthesize(_mission(f"specs/unrealizable/{name}.swarm"))
    assert not res.realizable
    assert res.explanation.kind == "liveness"
    assert [c.text for c in res.explanation.core] == [culprit]


def test_safety_violation_is_reported():
    text = open("specs/unrealizable/battery_drain.swarm").read().replace(
        "guarantee always eventually (goal & battery)",
        "guarantee always (!battery -> next home)").replace("start home vertical",
                                                            "start (3,0) vertical")
    res = synth.synthesize(load_text(text, "drain_safety.swarm").mission)
    assert not res.realizable
    assert res.explanation.kind == "safety"
    assert [c.text for c in res.explanation.core] == ["always (!battery -> next home)"]


def test_missing_start_state_is_explained():
    # the front end rejects this start already; synthesis must explain it too
    m = _mission("specs/paper_case.swarm")
    m = dataclasses.replace(m, start=dataclasses.replace(m.start, cells=((1, 0),)))
    res = synth.synthesize(m)
    assert not res.realizable
    assert res.explanation.kind == "start-missing"
    assert "only horizon may be used in 'corridor'" in res.explanation.message


def test_every_start_cell_must_win():
    text = open("specs/paper_case.swarm").read()
    text = text.replace("region corridor = cells (1,0) (2,0) (3,0)",
                        "region corridor = cells (1,0) (2,0) (3,0)\n"
                        "region starts = cells (0,0) (4,4)")
    ok = synth.synthesize(load_text(text.replace("start home vertical", "start starts horizon"),
                                    "s.swarm").mission)
    assert ok.realizable
    assert sorted(c for c, _ in ok.strategy.initial) == [(0, 0), (4, 4)]


def test_deterministic():
    m = _mission("specs/paper_case.swarm")
    a, b = synth.synthesize(m), synth.synthesize(m)
    assert a.strategy == b.strategy
    assert synth.synthesize(m, backend="explicit").strategy == a.strategy


def test_paper_strategy_shape():
    m = _mission("specs/contract_example.swarm")
    s = synth.synthesize(m).strategy
    assert s.initial == (((0, 0), 0),)
    assert s.initial_node((0, 0), (1,)) == 0 and s.initial_node((0, 0), (0,)) is None
    assert s.outputs[0] == ((0, 0), "vertical")
    assert s.size == 21


def test_random_missions_verified_and_backends_agree():
    realizable = 0
    for seed, m in random_missions(60):
        res = synth.synthesize(m)  # omega, cross-checked against the explicit game
        assert res.realizable == synth.synthesize(m, backend="explicit").realizable, seed
        if res.realizable:
            realizable += 1
            assert verify(m, res.strategy) == [], seed
    assert 10 <= realizable <= 50


GATE = """mission gate
workspace 5 x 3 cell 1.0
map
  . . # . .
  H . . . G
  . . # . .
end
legend
  H = home
  G = goal
end
region gate = cells (2,1)
swarm
  robots 3
  radius 0.05
  separation 0.3
  max_speed 5.0
end
formation column = (0, -0.35) (0, 0) (0, 0.35)
formation line = (-0.35, 0) (0, 0) (0.35, 0)
input open : bool
start home line
assume always eventually open
guarantee always (next gate -> next open)
guarantee always eventually goal
guarantee always eventually home
"""


def gate_mission(with_fairness: bool = True):
    text = GATE if with_fairness else GATE.replace("assume always eventually open\n", "")
    result = load_text(text, "gate.swarm")
    assert result.ok, result.diagnostics
    return result.mission


def test_environment_liveness_makes_waiting_winning():
    m = gate_mission()
    res = synth.synthesize(m)
    assert res.realizable
    assert verify(m, res.strategy) == []
    # somewhere the strategy waits next to the gate while it is closed
    s = res.strategy
    closed = (0,)
    waits = [n for n in range(s.size) if s.outputs[n][0] in ((1, 1), (3, 1))
             and any(s.next_node(n, e, closed) >= 0
                     and s.outputs[s.next_node(n, e, closed)] == s.outputs[n]
                     for e in ((0,), (1,)))]
    assert waits


def test_without_environment_liveness_the_gate_may_stay_shut():
    res = synth.synthesize(gate_mission(with_fairness=False))
    assert not res.realizable
    assert res.explanation.kind == "liveness"
    assert [c.text for c in res.explanation.core] == ["always (next gate -> next open)",
                                                      "always eventually goal"]


def _redirect(s, node, target):
    """`s` with node's move diagram copied, every node it leads to replaced by `target`."""
    choices = list(s.choices)

    def copy(ref):
        if ref >= 0:
            return target
        if ref == NOT_ADMISSIBLE:
            return ref
        k, when, children = s.choices[choice_index(ref)]
        choices.append((k, when, tuple(copy(c) for c in children)))
        return choice_ref(len(choices) - 1)

    moves = list(s.moves)
    moves[node] = copy(s.moves[node])
    return dataclasses.replace(s, moves=tuple(moves), choices=tuple(choices))


def test_verifier_catches_broken_strategies():
    m = _mission("specs/paper_case.swarm")
    s = synth.synthesize(m).strategy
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


def test_unused_bool_inputs_do_not_grow_the_strategy():
    """Inputs stay symbolic: k inputs nothing reads are never tested, so the tables are
    those of the mission without them (and the explicit game, 2^2k times larger, is not
    built above its limit)."""
    text = open("specs/paper_case.swarm").read()
    base = synth.synthesize(load_text(text, "p.swarm").mission).strategy
    for k in (4, 8):
        extra = "".join(f"input unused_{i} : bool\n" for i in range(k))
        m = load_text(text.replace("input battery : bool = true\n",
                                   "input battery : bool = true\n" + extra), "p.swarm").mission
        res = synth.synthesize(m)
        assert res.strategy is not None
        assert (res.strategy.moves, res.strategy.choices) == (base.moves, base.choices), k
        assert res.strategy.outputs == base.outputs
        assert res.details["cross_check"].startswith("skipped")


def test_ten_bool_inputs_are_decided_by_the_bdd_path_alone():
    m = _mission("specs/paper_signals.swarm")
    res = synth.synthesize(m)
    assert res.realizable
    assert res.details["cross_check"].startswith("skipped: the explicit game would have "
                                                 f"{44 * 4 ** 10} states")
    s = res.strategy
    assert s.size < 200 and len(s.choices) < 4000  # not nodes x 2^10 x 2^10
    assert verify_walks(m, s, walks=40, steps=300, seed=1) == []


def test_both_engines_give_the_same_strategy_on_random_missions():
    """Extraction reads either engine's ranks: equal strategies mean equal layers."""
    for seed, m in random_missions(30):
        a = synth.synthesize(m, cross_check=False)
        b = synth.synthesize(m, backend="explicit")
        assert a.realizable == b.realizable, seed
        assert a.strategy == b.strategy, seed
