"""Lint: warnings and information on valid missions; the example specs are lint-clean."""

from __future__ import annotations

from pathlib import Path

import pytest
from missions import SMALL_MAP

from swarmspec.diagnostics import Severity
from swarmspec.frontend import lint, load, load_text

BASE = SMALL_MAP + """\
swarm
  robots 3
end
formation line = (-0.35, 0) (0, 0) (0.35, 0)
input battery : bool = true
start home line
assume always eventually battery
guarantee always eventually goal
"""


def lint_codes(text: str) -> list[str]:
    result = load_text(text, "t.swarm")
    assert result.mission is not None, [d.message for d in result.diagnostics]
    return [d.code for d in result.diagnostics]


def test_clean_base() -> None:
    assert lint_codes(BASE) == []


def test_unused_region_warns() -> None:
    result = load_text(BASE + "region spare = cells (1,0)\n", "t.swarm")
    (d,) = result.diagnostics
    assert (d.code, d.severity, d.message) == ("W701", Severity.WARNING,
                                               "region 'spare' is declared but never used")
    assert (d.span.line, d.span.column) == (20, 8)
    assert result.mission is not None  # warnings do not stop the mission


def test_unused_legend_region_warns() -> None:
    text = BASE.replace("guarantee always eventually goal", "guarantee always eventually home")
    assert lint_codes(text) == ["W701", "W707"]  # goal unused; home is met at the start


def test_regions_used_only_by_only_start_or_other_regions_are_used() -> None:
    text = BASE + "region lane = cells (1,0) (2,0)\nregion wide = lane | home\nonly line in wide\n"
    assert lint_codes(text) == []


def test_unused_define_warns() -> None:
    assert lint_codes(BASE + "define low = !battery\n") == ["W704"]


def test_region_on_obstacles_and_empty_region_warn() -> None:
    text = BASE + "region wall = rect (1,1) .. (2,1)\nregion none = home & goal\n" \
                  "guarantee always !wall & !none\n"
    assert sorted(lint_codes(text)) == ["W703", "W705"]


def test_always_not_obstacle_is_information() -> None:
    result = load_text(BASE + "guarantee always !obstacle\n", "t.swarm")
    (d,) = result.diagnostics
    assert (d.code, d.severity) == ("I701", Severity.INFO)
    assert "never enters an obstacle cell" in d.message


def test_vacuous_by_map_in_other_shapes() -> None:
    assert lint_codes(BASE + "guarantee always (obstacle -> goal)\n") == ["I701"]
    assert lint_codes(BASE + "guarantee always !next obstacle\n") == ["I701"]


def test_tautology_is_information() -> None:
    assert lint_codes(BASE + "guarantee always (home | !home)\n") == ["I702"]
    assert lint_codes(BASE + "guarantee always true\n") == ["I702"]


def test_real_safety_is_not_flagged() -> None:
    assert lint_codes(BASE + "guarantee always (!battery -> !goal)\n") == []


def test_checks_are_a_tuple_of_functions() -> None:
    assert isinstance(lint.CHECKS, tuple) and all(callable(c) for c in lint.CHECKS)


SPECS = ["paper_case", "warehouse", "search_rescue", "corridor", "paper_case_strict"]


@pytest.mark.parametrize("name", SPECS)
def test_example_specs_are_lint_clean(name: str, repo_root: Path) -> None:
    path = Path("specs") / f"{name}.swarm"
    if not path.exists():
        pytest.skip(f"{path} is not written yet")
    result = load(path)
    assert result.mission is not None
    assert [d for d in result.diagnostics if d.severity is not Severity.INFO] == []


# --- issue 13: warnings that prevent unrealizable or vacuous missions ------------------------

def test_unused_input_warns() -> None:
    text = BASE.replace("assume always eventually battery\n", "")
    result = load_text(text, "t.swarm")
    (d,) = result.diagnostics
    assert d.code == "W706" and "'battery'" in d.message and "by 2" in d.message
    assert (d.span.line, d.span.column) == (16, 1)


def test_liveness_implied_by_assumption_or_start_warns() -> None:
    implied = BASE + "guarantee always eventually (battery | goal)\n"
    assert lint_codes(implied) == ["W707"]
    assert lint_codes(BASE + "guarantee always eventually (goal & battery)\n") == []
    parked = BASE.replace("eventually goal", "eventually (home | !battery)")
    assert lint_codes(parked) == ["W701", "W707"]
    # one liveness guarantee met at the start is fine while another makes the swarm move
    assert lint_codes(BASE + "guarantee always eventually home\n") == []


def test_assumption_about_the_swarm_warns() -> None:
    (d,) = load_text(BASE + "assume always eventually home\n", "t.swarm").diagnostics
    assert d.code == "W708" and "by staying" in d.message and "(0,1)" in d.message
    (d,) = load_text(BASE + "assume always (home -> battery & !battery)\n",
                     "t.swarm").diagnostics
    assert d.code == "W708" and "by moving" in d.message and "(0,0) in formation 'line'" \
        in d.message
    # a reaction to the swarm is what assumptions are for
    assert lint_codes(BASE + "assume always (goal -> next battery)\n") == []
    assert lint_codes(BASE + "assume always eventually (goal -> battery)\n") == []


@pytest.mark.slow  # games on random missions
def test_warnings_keep_their_promises_on_random_missions() -> None:
    """What the messages claim, measured on random missions: W710 (a liveness guarantee
    unreachable from the start) means unrealizable; E610 (assumptions no run keeps) means
    every run breaks an assumption, so the mission is realizable exactly when it is with
    its liveness guarantees dropped."""
    import sys
    from dataclasses import replace

    from swarmspec import pipeline
    from swarmspec.mission import ClauseKind
    from swarmspec.source import SourceFile

    sys.path.insert(0, str(Path(__file__).parent))
    from missions import random_mission_text

    seen = {"W710": 0, "E610": 0}
    for seed in range(40):
        source = SourceFile(f"r{seed}.swarm", random_mission_text(seed))
        plain = pipeline.lint_source(source)
        codes = {d.code for d in pipeline.check_assumptions(plain).diagnostics}
        if "W710" in codes:
            seen["W710"] += 1
            assert not pipeline.synthesize(plain).realizable, seed
        if "E610" in codes:
            seen["E610"] += 1
            mission = plain.mission
            assert mission is not None
            safe = replace(mission, guarantees=tuple(
                g for g in mission.guarantees if g.kind is not ClauseKind.LIVENESS))
            without = replace(plain, mission=safe)
            assert (pipeline.synthesize(plain).realizable
                    == pipeline.synthesize(without).realizable), seed
    assert seen["W710"] >= 3 and seen["E610"] >= 1, seen
