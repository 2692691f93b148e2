"""The simulator: environments, scenarios, the recorded run and its files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from swarmspec import record
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.simulation.contract import ControllerModule
from swarmspec.simulation.simulate import (
    RandomEnvironment,
    ScenarioError,
    load_scenario,
    simulate,
)

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "paper_case.swarm"
SCENARIO = ROOT / "specs" / "scenarios" / "paper_case.json"


@pytest.fixture(scope="module")
def paper(paper_controller: tuple[Mission, ControllerModule]
          ) -> tuple[Mission, ControllerModule]:
    return paper_controller


def test_same_seed_same_run(paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    a = simulate(module, mission, RandomEnvironment(seed=4), duration=10.0, dt=0.01)
    b = simulate(module, mission, RandomEnvironment(seed=4), duration=10.0, dt=0.01)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.word == b.word


@pytest.mark.slow  # closed-loop simulations
def test_random_environment_respects_the_assumptions(
        paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    for seed in range(3):
        run = simulate(module, mission, RandomEnvironment(seed=seed, stay=0.3), duration=30.0,
                       dt=0.01)
        assert run.assumption_violations == 0
        for now, nxt in zip(run.word, run.word[1:], strict=False):
            if not now.inputs["battery"]:  # the paper's two assumptions
                home = (0, 0) == now.cell
                assert nxt.inputs["battery"] == home, (now, nxt)


def test_scenario_event_waits_for_an_admissible_step(
        paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    run = simulate(module, mission, load_scenario(SCENARIO, mission), duration=30.0, dt=0.01)
    low = [letter for letter in run.word if not letter.inputs["battery"]]
    assert low, "the battery never went low"
    assert low[0].time_chosen >= 14.0
    assert low[0].cell != (0, 0)  # it drops away from home ...
    after = run.word[run.word.index(low[-1]) + 1]
    assert low[-1].cell == (0, 0) and after.inputs["battery"]  # ... and recharges at home


def test_props_are_the_true_propositions(paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    run = simulate(module, mission, load_scenario(SCENARIO, mission), duration=10.0, dt=0.01)
    first = run.word[0]
    assert first.props == ("battery", "home", "vertical")
    assert any("goal" in letter.props and "triangle" in letter.props for letter in run.word)


@pytest.mark.parametrize("content, message", [
    ("{not json", "not valid JSON"),
    ('["x"]', "the scenario must be an object, not a list"),
    ('{"initial": {"batery": true}}', "initial: unknown input 'batery' \\(did you mean "
                                      "'battery'\\?\\); the mission's inputs are: battery"),
    ('{"initial": {"battery": 3}}', "initial.battery must be true or false, not 3"),
    ('{"events": [{"set": {"battery": false}}]}', "events\\[0\\] needs 'time'"),
    # issue 12: a typo was silently ignored (and the run "satisfied the mission")
    ('{"initial": {"battery": true}, "event": [{"time": 1, "set": {"battery": false}}]}',
     "unknown key 'event' \\(did you mean 'events'\\?\\)"),
    # issue 12: an initial value contradicting `= true` was silently overridden
    ('{"initial": {"battery": false}}', "initial.battery is false, but the mission starts it "
                                        "at true \\(.*paper_case.swarm:50\\)"),
    ('{"events": [{"time": NaN, "set": {"battery": false}}]}', "NaN is not a number JSON"),
    ('{"events": [{"time": -1, "set": {"battery": false}}]}',
     "events\\[0\\].time must be >= 0, not -1"),
    ('{"events": [{"time": 1, "set": {}}]}', "events\\[0\\].set sets no input"),
    ('{"initial": {}, "initial": {"battery": false}}', "key 'initial' is given twice"),
    ("[" * 100_000, "nested more than 32 levels deep"),
    ('{"description": "[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[", "initial": {}}', None),
])
def test_bad_scenarios_are_clear_errors(tmp_path: Path, content: str,
                                        message: str | None) -> None:
    mission = load(PAPER).mission
    assert mission is not None
    path = tmp_path / "s.json"
    path.write_text(content, encoding="utf-8")
    if message is None:  # brackets inside a string are no nesting
        assert load_scenario(path, mission).events == []
        return
    with pytest.raises(ScenarioError, match=message) as info:
        load_scenario(path, mission)
    assert str(path) in str(info.value)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.json", mission)


def test_a_binary_scenario_is_a_clear_error(tmp_path: Path) -> None:
    """Reproduction: a binary --inputs file ended in a UnicodeDecodeError traceback."""
    mission = load(PAPER).mission
    assert mission is not None
    path = tmp_path / "s.json"
    path.write_bytes(bytes(range(256)))
    with pytest.raises(ScenarioError, match="not UTF-8 text .* \\(cannot read the scenario\\)"):
        load_scenario(path, mission)


def test_enumerated_inputs_and_initial_assumptions(tmp_path: Path) -> None:
    mission = load(ROOT / "specs" / "warehouse.swarm").mission
    assert mission is not None
    path = tmp_path / "s.json"
    path.write_text('{"events": [{"time": 3, "set": {"alarm": "smoke"}}]}', encoding="utf-8")
    with pytest.raises(ScenarioError, match="events\\[0\\].set.alarm must be one of none, "
                                            "fire, intruder, not \"smoke\""):
        load_scenario(path, mission)
    text = PAPER.read_text("utf-8").replace("input battery : bool = true",
                                            "input battery : bool\nassume battery")
    assumed = load_text(text, "p.swarm").mission
    assert assumed is not None
    path.write_text('{"initial": {"battery": false}}', encoding="utf-8")
    with pytest.raises(ScenarioError, match="initial.battery contradicts the assumption "
                                            "'battery' \\(p.swarm:51\\)"):
        load_scenario(path, assumed)
    path.write_text('{"initial": {"battery": true}}', encoding="utf-8")
    assert load_scenario(path, assumed).initial_values == {"battery": True}


def test_the_shipped_schema_is_a_valid_json_schema() -> None:
    from jsonschema import Draft202012Validator

    from swarmspec.simulation.scenario import base_schema

    Draft202012Validator.check_schema(base_schema())
    Draft202012Validator(base_schema()).validate(json.loads(SCENARIO.read_text("utf-8")))


def test_run_round_trips_through_its_files(tmp_path: Path,
                                           paper: tuple[Mission, ControllerModule]) -> None:
    mission, module = paper
    run = simulate(module, mission, RandomEnvironment(seed=1), duration=5.0, dt=0.01)
    record.save(run, tmp_path)
    back = record.load(tmp_path)
    np.testing.assert_array_equal(back.positions, run.positions)
    assert back.word == run.word
    header = (tmp_path / "trajectory.csv").read_text("utf-8").splitlines()[0].split(",")
    assert header == ["time", "x0", "y0", "x1", "y1", "x2", "y2", "target_column",
                      "target_row", "target_formation", "battery", "qp_mode"]
    lines = (tmp_path / "word.jsonl").read_text("utf-8").splitlines()
    assert len(lines) == len(run.word)
    assert set(json.loads(lines[0])) >= {"step", "inputs", "cell", "formation", "props"}
