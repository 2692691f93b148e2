"""The monitor's verdicts on a finite run, through the command line (issue 24): satisfied
(exit 0), violated with a witness (1), inconclusive with the waits of the liveness clauses it
cannot judge (3); 2 stays the "cannot read" of every command."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest
import runs

from swarmspec.cli import main
from swarmspec.record import Run, save

PARKED = runs.ROOT / "tests" / "golden" / "diagnostics" / "W711_not_well_separated.swarm"
"""The swarm waits in front of a door that stays shut while it waits there (W711)."""


def monitor_json(capsys: pytest.CaptureFixture[str], run_dir: Path) -> tuple[int, Any]:
    code = main(["monitor", "--format", "json", str(run_dir)])
    doc = json.loads(capsys.readouterr().out)
    return code, doc["result"]


def saved(run: Run, directory: Path) -> Path:
    save(run, directory)
    return directory


def test_a_parked_controller_is_inconclusive_not_satisfied(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The issue's case: parked in front of the door, the liveness assumption never met, the
    guarantee never visited: "the run satisfies the mission", exit 0, and the "run too
    short" row only in report.json."""
    out = tmp_path / "run"
    code = main(["simulate", str(PARKED), "--duration", "20", "--out", str(out), "-q"])
    text = capsys.readouterr().out
    assert code == 3, text
    assert "the run satisfies the mission" not in text
    # the text report shows the environment's liveness assumption, and the verdict says why
    assert "  assume always eventually open: never met in 20.0 s" in text
    assert "  guarantee always eventually (goal & open): never met in 20.0 s" in text
    assert text.rstrip().splitlines()[-1].startswith(
        "monitor: inconclusive: nothing failed, but the run ended waiting for 'guarantee "
        "always eventually (goal & open)' (never met in 20.0 s")
    assert "the environment never met 'assume always eventually open'" in text
    code, result = monitor_json(capsys, out)
    verdict = result["verdict"]
    assert code == 3 and verdict["kind"] == "inconclusive" and verdict["exit_code"] == 3
    assert verdict["pending"] == ["guarantee always eventually (goal & open)",
                                  "assume always eventually open"]
    waits = {s["text"]: s for s in result["liveness"]}
    assert waits["always eventually open"]["waiting_seconds"] == pytest.approx(20.0, abs=0.02)
    assert waits["always eventually open"]["longest_met_seconds"] is None


def test_a_guarantee_waited_for_longer_than_ever_before_is_inconclusive(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The goal was reached after 24 s; the swarm then went home on a low battery and set
    off again. A run that ends there, 28.5 s after the goal (longer than it ever waited for
    the goal), cannot tell whether the swarm would get back; the same run going on to the
    goal again is judged."""
    mission = runs.paper_mission()
    late = runs.build_run(mission, runs.GOOD_STEPS + runs.RETURN_STEPS)
    again = runs.build_run(mission, runs.GOOD_STEPS + runs.RETURN_STEPS + runs.GOOD_STEPS[3:])
    code, result = monitor_json(capsys, saved(again, tmp_path / "again"))
    assert code == 0 and result["verdict"]["kind"] == "satisfied"
    code, result = monitor_json(capsys, saved(late, tmp_path / "late"))
    assert code == 3 and result["verdict"]["pending"] == [
        "guarantee always eventually (goal & triangle)"]
    goal = next(s for s in result["liveness"] if "goal" in s["text"])
    assert goal["waiting_seconds"] == pytest.approx(28.5)
    assert goal["longest_met_seconds"] == pytest.approx(24.0)
    assert main(["monitor", str(tmp_path / "late")]) == 3
    assert ("1 visit(s), longest wait 28.5 s (14 steps), 28.5 s waiting at the end, longer "
            "than any wait that ended in a visit (24.0 s)") in capsys.readouterr().out


def test_satisfied_and_violated_with_a_witness(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    good = runs.good_run()
    assert main(["monitor", str(saved(good, tmp_path / "good"))]) == 0
    text = capsys.readouterr().out
    assert text.rstrip().splitlines()[-1] == (
        "monitor: satisfied: the run satisfies the mission (every liveness guarantee was met "
        "again within its longest wait)")
    assert "  guarantee always eventually (goal & triangle): 1 visit(s)" in text
    u = good.velocities.copy()
    u[300, 1] = (6.0, 0.0)
    u[100, 0] = (7.0, 0.0)
    code, result = monitor_json(capsys, saved(replace(good, velocities=u), tmp_path / "fast"))
    verdict = result["verdict"]
    assert code == 1 and verdict["kind"] == "violated"
    # the witness is the earliest failure
    assert verdict["witness"]["kind"] == "speed"
    assert verdict["witness"]["time"] == pytest.approx(float(good.times[100]))
    assert "robot 0 moves at 7.000 m/s" in verdict["reason"]


def test_a_broken_assumption_is_satisfied_whatever_liveness_waits(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """GR(1) owes nothing once the inputs break an assumption: the run stops before the goal,
    yet it is satisfied, not inconclusive."""
    steps = [((0, 0), "vertical", runs.OFF)] + runs.GOOD_STEPS[1:9]
    mission = runs.paper_mission()
    broken = runs.build_run(mission, steps, assumption_bad=[0])
    code, result = monitor_json(capsys, saved(broken, tmp_path / "broken"))
    assert code == 0 and result["verdict"]["kind"] == "satisfied"
    assert "broke an assumption at step 0" in result["verdict"]["reason"]
    honest = runs.build_run(mission, runs.GOOD_STEPS[:9])
    code, result = monitor_json(capsys, saved(honest, tmp_path / "honest"))
    assert code == 3 and result["verdict"]["kind"] == "inconclusive"
