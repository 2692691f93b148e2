"""omega's own GR(1) solver (`omega_backend`) against the default back end: verdicts on every
spec and on random missions, winning sets state by state, and omega's transducer."""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import pytest
from missions import GATE_MAP, random_missions

from swarmspec import synthesis as synth
from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction.feasibility import Abstraction, Pruned, abstract
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.synthesis import bdd_game, fixpoint
from swarmspec.synthesis import omega_backend as ob

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.swarm")) + sorted((ROOT / "specs/unrealizable").glob(
    "*.swarm"))
KINDS = ("start-missing", "init-guarantee")
"""Explanation kinds both back ends decide the same way (the lost game is explained apart)."""


def _mission(path: Path) -> Mission:
    result = load(str(path))
    assert result.ok, [d.message for d in result.diagnostics]
    assert result.mission is not None
    return result.mission


def _text_mission(text: str) -> Mission:
    result = load_text(text, "omega_test.swarm")
    assert result.ok, [d.message for d in result.diagnostics]
    assert result.mission is not None
    return result.mission


def check_transducer(m: Mission, res: ob.OmegaResult) -> None:
    """omega's transducer is a non-empty action whose moves are DFTS edges keeping the safety
    guarantees, with a move for every admissible next input valuation from every start and
    from every state the closed loop reaches (none at all if the environment has no admissible
    input there)."""
    aut = res.automaton
    impl, env, system = aut.action["impl"], aut.action["env"], aut.action["sys"]
    moves = impl & env
    assert res.transducer_nodes == len(impl) > 1 and impl != aut.false
    assert moves & ~system == aut.false, "a transducer move is not a DFTS edge"
    has_move = aut.forall(aut.varlist["env'"], ~env | aut.exist(aut.varlist["impl'"], moves))
    init = aut.init["env"] & aut.init["impl"]
    for cell in m.start.cells:
        at = {ob.X: cell[0], ob.Y: cell[1]}
        assert aut.let(at, init) & ~aut.let(at, has_move) == aut.false, (
            f"start {cell} has no move for some admissible inputs")
    state = aut.varlist["env"] + aut.varlist["impl"]
    reached, old = init, None
    while reached != old:
        old = reached
        post = aut.exist(state, reached & moves)
        reached |= aut.replace_with_unprimed(state, post)
    assert reached & ~has_move == aut.false, "the closed loop reaches a state with no move"


def geometric(m: Mission) -> Abstraction:
    """The geometric DFTS as the abstraction (no QP stage: quick, and both engines still solve
    the same game)."""
    d = dfts_mod.build(m)
    return Abstraction(d, d, Pruned((), 0), {})


def agree(m: Mission, label: str, a: Abstraction | None = None) -> tuple[bool, ob.OmegaResult]:
    """Both back ends on one abstraction (the QP-feasible one unless given): same verdict,
    same initial-condition reasons; a realizable verdict comes with a working transducer."""
    a = abstract(m) if a is None else a
    ours = synth.synthesize(m, abstraction=a)
    res = ob.synthesize(m, a.dfts)
    assert res.realizable == ours.realizable, (
        f"{label}: default {ours.realizable}, omega {res.realizable} ({res.reason})")
    out = res.as_result()
    assert out.backend == "omega" and isinstance(out.stats, synth.OmegaStats)
    assert out.stats.transducer_nodes == res.transducer_nodes
    assert out.states == ours.states and out.edges == ours.edges
    if res.realizable:
        assert out.explanation is None
        if res.automaton.init["env"] != res.automaton.false:
            check_transducer(m, res)
    else:
        assert ours.explanation is not None and out.explanation is not None
        assert out.explanation.message
        if ours.explanation.kind in KINDS or out.explanation.kind in KINDS:
            assert out.explanation.kind == ours.explanation.kind, label
            assert out.explanation.core == ours.explanation.core, label
    return res.realizable, res


def both(m: Mission) -> tuple[ob.OmegaResult, synth.SynthesisResult]:
    """omega and the default back end on the geometric DFTS."""
    a = geometric(m)
    return ob.synthesize(m, a.dfts), synth.synthesize(m, abstraction=a)


@pytest.mark.slow  # omega on every spec
@pytest.mark.parametrize("path", SPECS, ids=[str(p.relative_to(ROOT)) for p in SPECS])
def test_specs_agree(path: Path) -> None:
    realizable, res = agree(_mission(path), path.name)
    assert realizable == (path.parent.name != "unrealizable")
    if realizable:
        assert {"omega model", "omega solve", "omega transducer"} <= set(res.timings)


@pytest.mark.slow  # omega against bdd on random missions
def test_random_missions_agree() -> None:
    verdicts = []
    for seed, m in random_missions(20, first_seed=3000):
        realizable, _ = agree(m, f"seed {seed}", geometric(m))
        verdicts.append(realizable)
    assert any(verdicts) and not all(verdicts)


def _valuations(m: Mission) -> list[tuple[Any, ...]]:
    return list(itertools.product(*(range(len(i.domain)) if not i.is_bool else (False, True)
                                    for i in m.inputs)))


@pytest.mark.slow  # omega against bdd on random missions
def test_winning_sets_agree_on_random_missions() -> None:
    """Not only the verdict: at every DFTS state and input valuation, omega's winning set and
    swarmspec's fixpoint say the same (on the geometric DFTS, to keep it quick)."""
    compared = won = 0
    for seed, m in random_missions(30, first_seed=4000):
        if math.prod(len(i.domain) for i in m.inputs) > 16:
            continue
        d = dfts_mod.build(m)
        if not all(d.has_state(c, m.start.formation) for c in m.start.cells):
            continue  # omega stops before building the game
        res = ob.synthesize(m, d)
        g = bdd_game.build(m, d)
        z = fixpoint.solve(g).z
        aut = res.automaton
        for (cell, form), values in itertools.product(d.states(), _valuations(m)):
            f = d.formations.index(form)
            ours = bdd_game.holds(g.space, z, {
                bdd_game.X: cell[0], bdd_game.Y: cell[1], bdd_game.F: f,
                **{bdd_game.input_var(k): v for k, v in enumerate(values)}})
            theirs = aut.let({ob.X: cell[0], ob.Y: cell[1], ob.F: f,
                              **{ob.input_var(k): v for k, v in enumerate(values)}},
                             res.winning) == aut.true
            assert ours == theirs, f"seed {seed}: {cell} {form} {values}"
            compared += 1
            won += ours
    assert compared > 1000 and 0 < won < compared


GATE = GATE_MAP + """assume always eventually open
assume always eventually mode != alarm
assume always (mode == alarm -> next mode != calm)
guarantee always (next gate -> next open)
guarantee always (mode == alarm -> !goal)
guarantee always eventually goal
guarantee always eventually home
"""


@pytest.mark.parametrize("edit, realizable", [
    ("", True),
    ("assume always eventually open\n", False),  # the gate may stay shut
    ("assume always eventually mode != alarm\n", False),  # the alarm may never end
    ("guarantee always eventually home\n", True),
])
def test_gate_with_fairness_and_enums(edit: str, realizable: bool) -> None:
    m = _text_mission(GATE.replace(edit, "") if edit else GATE)
    res, ours = both(m)
    assert res.realizable == realizable == ours.realizable
    if realizable:
        check_transducer(m, res)


BASE = GATE[:GATE.index("assume")]
"""The gate map, formations and inputs, without clauses."""


@pytest.mark.parametrize("clauses, realizable", [
    # the enum's domain binds the environment: some value always holds
    ("guarantee always eventually (mode == calm | mode == busy | mode == alarm)\n", True),
    # implication form: the system need not answer inputs the assumptions exclude
    ("assume always next !open\nguarantee always (next open -> next goal)\n", True),
    # Mealy: the system switches formation as it reads the next input
    ("guarantee always (next open -> next column)\nguarantee always (next !open -> next line)\n",
     True),
    ("guarantee always (open -> next column)\nguarantee always (next !open -> next line)\n"
     "assume always (open -> next open)\n", True),
    ("guarantee always (next open -> next goal)\n", False),
    # no admissible next input: the system has won
    ("assume mode == busy\nassume always (mode == busy -> next false)\n"
     "guarantee always eventually (goal & home)\n", True),
])
def test_semantics_match(clauses: str, realizable: bool) -> None:
    """Verdicts that hang on one semantic choice each (enum domains, plus_one, Mealy)."""
    m = _text_mission(BASE + clauses)
    res, ours = both(m)
    assert res.realizable == realizable == ours.realizable, res.reason
    if realizable:
        check_transducer(m, res)


def test_every_start_cell_must_win() -> None:
    """From home the swarm can stay home; from goal it may not leave: one losing start cell
    loses the mission, and only that cell is named."""
    ends = BASE.replace("start home line", "region ends = cells (0,1) (4,1)\nstart ends line")
    clauses = "guarantee always (goal -> next goal)\nguarantee always eventually home\n"
    res, ours = both(_text_mission(ends + clauses))
    assert not res.realizable and not ours.realizable
    assert "start (4,1) line" in res.reason
    res, ours = both(_text_mission(BASE + clauses))
    assert res.realizable and ours.realizable


def test_initial_guarantee_is_checked_at_the_start() -> None:
    res, ours = both(_text_mission(GATE + "guarantee goal\n"))
    assert not res.realizable and res.kind == "init-guarantee"
    assert ours.explanation is not None and ours.explanation.kind == res.kind
    assert [c.text for c in res.core] == ["goal"]
    assert "start (0,1) line" in res.reason
    res, ours = both(_text_mission(GATE + "guarantee !goal\n"))
    assert res.realizable and ours.realizable


def test_no_admissible_start_is_won_vacuously() -> None:
    m = _text_mission(GATE.replace("input open : bool", "input open : bool = true")
                      + "assume !open\n")
    res, ours = both(m)
    assert res.realizable and ours.realizable and res.transducer_nodes == 0


def test_missing_start_state() -> None:
    m = _text_mission(GATE.replace("start home line", "start gate tall").replace(
        "input open", "formation tall = (0, -0.9) (0, 0) (0, 0.9)\ninput open"))
    assert not dfts_mod.build(m).has_state((2, 1), "tall")
    res, ours = both(m)
    why = res.as_result().explanation
    assert not res.realizable and why is not None and why.kind == "start-missing"
    assert ours.explanation is not None and ours.explanation.kind == why.kind
    assert "not in the transition system" in why.message

