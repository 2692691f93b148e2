"""`swarmspec explain`: the reason class and the cores of every unrealizable mission (golden
files in tests/golden/explain/), and its counter-play replayed against the game."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
from goldens import assert_golden

from swarmspec import pipeline
from swarmspec.synthesis import bdd_game
from swarmspec.synthesis.counter import Play, Position
from swarmspec.synthesis.extract import successors
from swarmspec.synthesis.reasons import CLASSES

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs" / "unrealizable").glob("*.swarm"))
GOLDEN = ROOT / "tests" / "golden" / "explain"


def _explained(path: Path) -> pipeline.Explained:
    checked = pipeline.lint_file(path)
    assert checked.ok
    return pipeline.explain(checked)


def _summary(explained: pipeline.Explained) -> dict[str, Any]:
    d = explained.diagnosis
    assert d is not None
    return {"class": d.reason.kind, "reason": d.reason.line,
            "guarantees": [c.text for c in d.guarantees],
            "assumptions": [c.text for c in d.assumptions],
            "assumptions_role": d.assumptions_role,
            "pruned_kinds": [k.kind for k in explained.pruned]}


def test_every_reason_class_has_a_mission() -> None:
    found = {json.loads(p.read_text("utf-8"))["class"] for p in GOLDEN.glob("*.json")}
    assert found == set(CLASSES)
    assert len(SPECS) >= 11


@pytest.mark.slow  # counter-strategies of every unrealizable spec
@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_reason_class_and_core(path: Path, update_goldens: bool) -> None:
    explained = _explained(path)
    got = _summary(explained)
    golden = GOLDEN / f"{path.stem}.json"
    assert_golden(golden, json.dumps(got, indent=1, sort_keys=True) + "\n", update_goldens,
                  "reason class and core")
    d = explained.diagnosis
    assert d is not None
    if d.reason.kind != "initial" or d.play is not None:
        assert d.play is not None and d.game is not None
        replay(d.game, d.play)


def _bits(game: bdd_game.Game, pos: Position, primed: bool = False) -> dict[str, bool]:
    p = "'" if primed else ""
    f, c, r = pos.state
    values: dict[str, int | bool] = {bdd_game.F + p: f, bdd_game.X + p: c, bdd_game.Y + p: r}
    values.update({bdd_game.input_var(k) + p: v for k, v in enumerate(pos.inputs)})
    return game.space.assignment(values)


def _true(game: bdd_game.Game, u: Any, bits: dict[str, bool]) -> bool:
    return bool(game.bdd.let(bits, u) == game.bdd.true)


def replay(game: bdd_game.Game, play: Play) -> None:
    """Every step legal for both sides, and the swarm loses: the loop meets every liveness
    assumption and misses a liveness guarantee, or the swarm is left without a move."""
    cl = game.clauses
    first = play.positions[0]
    assert _true(game, cl.init_inputs, _bits(game, first))
    steps = list(zip(play.positions, play.positions[1:], strict=False))
    if play.loop is not None:
        steps.append((play.positions[-1], play.positions[play.loop]))
    for a, b in steps:
        both = {**_bits(game, a), **_bits(game, b, primed=True)}
        assert _true(game, cl.env_safety, both), (a, b)
        assert game.dfts.has_edge(_state(game, a), _state(game, b)), (a, b)
        assert _true(game, game.dfts_rel & cl.sys_safety, both), (a, b)
    if play.loop is None:
        last = play.positions[-1]
        assert play.blocked is not None
        for s in successors(game.dfts, last.state):
            both = {**_bits(game, last), **_bits(game, Position(s, play.blocked), True)}
            assert _true(game, cl.env_safety, both)
            assert not _true(game, game.dfts_rel & cl.sys_safety, both), s
        return
    loop = play.positions[play.loop:]
    for goal in cl.env_goals:
        assert any(_true(game, goal, _bits(game, p)) for p in loop)
    assert play.denied is not None
    assert not any(_true(game, cl.sys_goals[play.denied], _bits(game, p)) for p in loop)


def _state(game: bdd_game.Game, pos: Position) -> tuple[tuple[int, int], str]:
    f, c, r = pos.state
    return (c, r), game.mission.formation_names[f]


def test_counter_play_with_liveness_assumptions() -> None:
    """The environment must visit its liveness assumptions in the loop while it denies the
    goal: battery_drain with 'the battery recharges infinitely often' assumed."""
    text = (ROOT / "specs" / "unrealizable" / "battery_drain.swarm").read_text("utf-8")
    text = text.replace("guarantee always eventually battery\n",
                        "assume always eventually (battery | !home)\n")
    from swarmspec.source import SourceFile

    checked = pipeline.lint_source(SourceFile("drain_live.swarm", text))
    assert checked.ok
    explained = pipeline.explain(checked)
    d = explained.diagnosis
    assert d is not None and d.play is not None and d.game is not None
    assert d.game.clauses.env_goals
    replay(d.game, d.play)
    assert "always eventually (battery | !home)" in [c.text for c in d.assumptions]


def test_realizable_mission_has_no_diagnosis() -> None:
    explained = _explained(ROOT / "specs" / "paper_case.swarm")
    assert explained.result.realizable and explained.diagnosis is None


@pytest.mark.parametrize("path", [*SPECS, ROOT / "specs" / "paper_case.swarm",
                                  ROOT / "specs" / "warehouse.swarm"], ids=lambda p: p.stem)
@pytest.mark.parametrize("search", ["plain", "sparse"])
def test_reachable_is_networkx_descendants(path: Path, search: str,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """Both breadth-first searches of `reach.reachable` (plain below SPARSE_SEARCH_STATES,
    scipy's above) against networkx on the DFTS."""
    import networkx as nx

    from swarmspec.abstraction import reach

    monkeypatch.setattr(reach, "SPARSE_SEARCH_STATES", 10**9 if search == "plain" else 0)

    checked = pipeline.lint_file(path)
    assert checked.mission is not None and checked.dfts is not None
    d, names = checked.dfts, checked.mission.formation_names
    starts = reach.start_keys(checked.mission)
    graph = d.to_networkx()
    expected = set()
    for f, c, r in starts:
        if ((c, r), names[f]) in graph:
            expected |= {((c, r), names[f])} | nx.descendants(graph, ((c, r), names[f]))
    seen = reach.reachable(d, starts)
    got = {((int(c), int(r)), names[f]) for f, c, r in zip(*seen.nonzero(), strict=True)}
    assert got == expected
