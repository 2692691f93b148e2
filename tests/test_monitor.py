"""The monitor on hand-made runs: a good run passes, every kind of bad run is caught."""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import runs

from swarmspec import monitor
from swarmspec.cli.monitor import check_run
from swarmspec.formula import Value
from swarmspec.mission import Mission
from swarmspec.monitor import EXCUSED, FAILURE, WARNING, check
from swarmspec.record import Run, save


@pytest.fixture(scope="module")
def mission() -> Mission:
    return runs.paper_mission()


@pytest.fixture(scope="module")
def good(mission: Mission) -> Run:
    return runs.good_run(mission)


def failing_kinds(report: monitor.MonitorReport) -> set[str]:
    return {f.kind for f in report.failures()}


def sample(run: Run, t: float) -> int:
    return int(np.searchsorted(run.times, t))


def test_good_run_passes(mission: Mission, good: Run) -> None:
    report = check(mission, good)
    assert report.ok, monitor.render_table(report)
    assert monitor.exit_code(report) == 0
    assert all(r.result == "ok" for r in report.rows)
    assert {r.check for r in report.rows} == set(monitor.CHECK_ORDER)
    live = {s.text: s for s in report.liveness}
    goal = next(s for t, s in live.items() if "goal" in t)
    assert goal.visits == 1 and goal.longest_gap_steps == 12
    assert report.stats["min_separation"] == pytest.approx(0.35)


def test_long_run_with_battery_episode_passes(mission: Mission) -> None:
    report = check(mission, runs.long_run(mission))
    assert report.ok, monitor.render_table(report)


def test_collision(mission: Mission, good: Run) -> None:
    def collide(t: np.ndarray, p: np.ndarray) -> None:
        k = sample(good, 3.0)
        p[k:k + 5, 1] = p[k:k + 5, 0] + [0.1, 0.0]
    report = check(mission, runs.edit_positions(good, collide))
    assert failing_kinds(report) >= {"separation"}
    finding = report.of("separation")[0]
    assert "0.100 m apart" in finding.message and finding.time == pytest.approx(3.0)
    assert len(report.of("separation")) == 1  # one finding per episode


def test_robot_inside_an_obstacle(mission: Mission, good: Run) -> None:
    def into_obstacle(t: np.ndarray, p: np.ndarray) -> None:
        p[sample(good, 5.0), 2] = (1.5, 1.5)  # centre of obstacle cell (1, 1)
    report = check(mission, runs.edit_positions(good, into_obstacle))
    assert "obstacles" in failing_kinds(report)
    assert "(1, 1)" in report.of("obstacles")[0].message


def test_disc_touching_an_obstacle_corner_is_caught_exactly(mission: Mission,
                                                             good: Run) -> None:
    # (1, 1) is an obstacle; a disc of radius 0.05 centred 0.04 m diagonally off its corner
    # (1, 1) overlaps it; 0.06 m off does not. Cell (0, 0) and (0, 1), (1, 0) are free.
    def near(d: float) -> Callable[[np.ndarray, np.ndarray], None]:
        def edit(t: np.ndarray, p: np.ndarray) -> None:
            p[sample(good, 0.5), 0] = (1.0 - d / np.sqrt(2), 1.0 - d / np.sqrt(2))
        return edit
    assert "obstacles" in failing_kinds(check(mission, runs.edit_positions(good, near(0.04))))
    assert "obstacles" not in failing_kinds(check(mission,
                                                  runs.edit_positions(good, near(0.06))))


def test_robot_outside_the_workspace(mission: Mission, good: Run) -> None:
    def outside(t: np.ndarray, p: np.ndarray) -> None:
        p[sample(good, 1.0), 0] = (0.02, 0.5)  # the disc crosses x = 0
    report = check(mission, runs.edit_positions(good, outside))
    assert "boundary" in failing_kinds(report)
    assert "by 0.030 m" in report.of("boundary")[0].message


def test_skipped_liveness(mission: Mission) -> None:
    short = runs.build_run(mission, runs.GOOD_STEPS[:9])  # stops before the goal
    strict = check(mission, short, require_liveness=True)
    assert failing_kinds(strict) == {"liveness"}
    assert "never visited" in strict.of("liveness")[0].message
    lenient = check(mission, short)  # default: 8 steps is too short to judge
    assert lenient.ok and lenient.row("liveness").result == "warn"
    assert check(mission, short, require_liveness=False).ok


def test_liveness_required_by_default_on_long_runs(mission: Mission) -> None:
    steps = runs.GOOD_STEPS[:9]
    loop = [runs.GOOD_STEPS[8], runs.GOOD_STEPS[7]] * (monitor.liveness_horizon(mission) // 2)
    report = check(mission, runs.build_run(mission, steps + loop))
    assert failing_kinds(report) == {"liveness"}


def test_positions_jumping_faster_than_max_speed(mission: Mission, good: Run) -> None:
    def jump(t: np.ndarray, p: np.ndarray) -> None:
        p[sample(good, 9.0):, 2] += (0.0, 0.3)  # 0.3 m in one 0.05 s sample: 6 m/s
    report = check(mission, runs.edit_positions(good, jump))
    assert "motion" in failing_kinds(report) and "speed" not in failing_kinds(report)
    assert report.of("motion")[0].message.startswith("robot 2 moves 0.3")


def test_too_slow_step(mission: Mission) -> None:
    slow = runs.build_run(mission, runs.GOOD_STEPS, step_times={4: 5.0})
    report = check(mission, slow)
    assert failing_kinds(report) == {"settle"}
    assert report.of("settle")[0].step == 4
    # 4.1 s is within the 5 % allowance on settle_time 4 s
    assert check(mission, runs.build_run(mission, runs.GOOD_STEPS, step_times={4: 4.1})).ok


def test_unreached_target_at_the_end(mission: Mission) -> None:
    # the run ends 1 s into the last step: fine
    cut = runs.build_run(mission, runs.GOOD_STEPS, unreached_last=True)
    assert cut.word[-1].time_reached is None
    assert check(mission, cut).ok
    # the same, but the run went on for 10 s without reaching it
    stale = replace(cut, times=np.concatenate([cut.times, [cut.times[-1] + 10.0]]),
                    positions=np.concatenate([cut.positions, cut.positions[-1:]]),
                    velocities=np.concatenate([cut.velocities, cut.velocities[-1:] * 0]))
    assert failing_kinds(check(mission, stale)) == {"settle"}


def test_speed_violation(mission: Mission, good: Run) -> None:
    u = good.velocities.copy()
    u[sample(good, 7.0), 1] = (6.0, 0.0)
    report = check(mission, replace(good, velocities=u))
    assert failing_kinds(report) == {"speed"}
    assert "6.000 m/s" in report.of("speed")[0].message


def test_broken_safety_guarantee(mission: Mission) -> None:
    steps = runs.GOOD_STEPS[:9] + [((3, 2), "vertical", runs.ON), ((4, 2), "vertical", runs.ON)]
    report = check(mission, runs.build_run(mission, steps))
    assert {"safety", "obstacles"} <= failing_kinds(report)
    bad = report.of("safety")
    assert [f.step for f in bad] == [9] and "!obstacle" in bad[0].message
    assert monitor.exit_code(report) == 1


def test_only_rule(mission: Mission) -> None:
    steps = runs.GOOD_STEPS[:1] + [((1, 0), "vertical", runs.ON)]
    report = check(mission, runs.build_run(mission, steps))
    assert "only" in failing_kinds(report)


def test_broken_assumption_excuses_later_guarantees() -> None:
    mission = runs.paper_mission_with("guarantee always (!battery -> next !goal)")
    steps = runs.GOOD_STEPS + [((3, 4), "triangle", runs.OFF),
                               ((3, 3), "triangle", runs.ON)]   # battery back away from home
    run = runs.build_run(mission, steps, assumption_bad=[14])
    report = check(mission, run)
    assert report.assumption_broken_at == 13
    assert report.ok, monitor.render_table(report)
    assert report.row("assumptions").result == "warn"
    assert report.row("safety").result == "excused"
    assert [f.severity for f in report.of("safety")] == [EXCUSED]
    # the same guarantee broken with admissible inputs is a failure
    honest = runs.build_run(mission, runs.GOOD_STEPS + [((3, 4), "triangle", runs.OFF),
                                                        ((3, 3), "triangle", runs.OFF)])
    assert failing_kinds(check(mission, honest)) == {"safety"}


def test_declared_initial_input_value(mission: Mission) -> None:
    steps = [((0, 0), "vertical", runs.OFF)] + runs.GOOD_STEPS[1:9]
    report = check(mission, runs.build_run(mission, steps, assumption_bad=[0]))
    assert report.assumption_broken_at == 0
    assert "declares True" in report.of("assumptions")[0].message


def test_recorder_disagreement_is_a_warning(mission: Mission, good: Run) -> None:
    word = list(good.word)
    word[3] = replace(word[3], assumption_ok=False)
    report = check(mission, replace(good, word=tuple(word)))
    assert report.ok and report.row("assumptions").result == "warn"


def test_qp_failures_are_a_warning(mission: Mission, good: Run) -> None:
    report = check(mission, replace(good, qp_failures=3))
    assert report.ok and report.row("qp").result == "warn"
    assert report.of("qp")[0].severity == WARNING


def test_false_arrival_claim(mission: Mission, good: Run) -> None:
    """Arrival is judged by where the robots are: in the letter's cell, in its formation."""
    letter = good.word[5]
    reached = letter.time_reached
    assert reached is not None

    def shifted(dy: float) -> Run:
        def edit(t: np.ndarray, p: np.ndarray) -> None:
            k = sample(good, reached)
            p[k - 2:k + 3] += (0.0, dy)
        return runs.edit_positions(good, edit)

    # 0.2 m off the centre is beyond goal_tolerance, but still in the cell: that is arrival
    assert "arrival" not in failing_kinds(check(mission, shifted(0.2)))
    report = check(mission, shifted(0.8))
    assert "arrival" in failing_kinds(report)
    assert "m outside that cell" in report.of("arrival")[0].message

    def bent(t: np.ndarray, p: np.ndarray) -> None:
        k = sample(good, reached)
        p[k - 2:k + 3, 0] += (0.0, 0.1)
    report = check(mission, runs.edit_positions(good, bent))
    assert "arrival" in failing_kinds(report)
    assert "formation error 0.100 m" in report.of("arrival")[0].message


def test_arrival_does_not_trust_the_controllers_tolerances(mission: Mission) -> None:
    """Issue 10: with goal_tolerance 100 every letter "arrives" at once while the centroid
    never leaves the start cell; the monitor sees it."""
    loose = replace(mission, params=replace(mission.params, goal_tolerance=100.0))
    run = runs.good_run(loose)
    still = runs.edit_positions(run, lambda t, p: p.__setitem__(
        slice(None), p[0][None, :, :]))
    report = check(loose, still)
    assert "arrival" in failing_kinds(report)


def test_bad_record(mission: Mission, good: Run) -> None:
    report = check(mission, replace(good, positions=good.positions[:, :2]))
    assert failing_kinds(report) == {"record"} and not report.ok
    assert not check(mission, replace(good, word=())).ok


def test_render_and_json(mission: Mission, good: Run) -> None:
    u = good.velocities.copy()
    u[10, 0] = (9.0, 0.0)
    report = check(mission, replace(good, velocities=u))
    text = monitor.render_table(report)
    assert "speed        FAIL" in text and "failure[speed]" in text
    data = monitor.report_json(report)
    json.dumps(data)
    assert data["ok"] is False
    findings = data["findings"]
    assert isinstance(findings, list)
    assert any(f["kind"] == "speed" and f["severity"] == FAILURE for f in findings)


def test_monitor_command(tmp_path: Path, mission: Mission, good: Run,
                         capsys: pytest.CaptureFixture[str]) -> None:
    save(good, tmp_path / "run")
    assert check_run(tmp_path / "run") == 0
    assert "the run satisfies the mission" in capsys.readouterr().out
    u = good.velocities.copy()
    u[10, 0] = (9.0, 0.0)
    save(replace(good, velocities=u), tmp_path / "bad")
    assert check_run(tmp_path / "bad", runs.PAPER, fmt="json") == 1
    assert json.loads(capsys.readouterr().out)["ok"] is False
    assert check_run(tmp_path / "missing") == 2


def test_enum_inputs_and_compare() -> None:
    from swarmspec.frontend import load
    mission = load(runs.ROOT / "specs" / "warehouse.swarm").mission
    assert mission is not None
    calm: dict[str, Value] = {"alarm": "none"}
    fire: dict[str, Value] = {"alarm": "fire"}
    ok_steps = [((0, 4), "vertical", calm), ((0, 4), "vertical", fire),
                ((0, 5), "vertical", fire)]
    report = check(mission, runs.build_run(mission, ok_steps))
    assert "safety" not in failing_kinds(report), monitor.render_table(report)
    # during a fire the swarm enters the aisles: 'evacuate & !aisles -> next !aisles'
    bad_steps = [((0, 4), "vertical", calm), ((0, 4), "vertical", fire),
                 ((1, 4), "vertical", fire)]
    bad = check(mission, runs.build_run(mission, bad_steps)).of("safety")
    assert [f.step for f in bad] == [1] and "aisles" in bad[0].message


def test_unvisited_liveness_assumption_releases_liveness_guarantees() -> None:
    mission = runs.paper_mission_with("assume always eventually !battery")
    short = runs.build_run(mission, runs.GOOD_STEPS[:9])   # battery never low, goal never reached
    report = check(mission, short, require_liveness=True)
    assert report.ok and report.row("liveness").result == "warn"
    assert "the swarm may be waiting for the environment" in report.of("liveness")[0].message
    assert report.verdict is not None and report.verdict.kind == monitor.INCONCLUSIVE


def test_formations_are_checked_up_to_the_assignment(mission: Mission, good: Run) -> None:
    """Issue 11: which robot holds which slot is the controller's choice. Robots 0 and 1
    trade places for the whole run: fine when the letters record that assignment (or none:
    the shape is what counts), an arrival failure when they claim robot i holds slot i."""
    swap = [1, 0, 2]
    traded = replace(good, positions=good.positions[:, swap], velocities=good.velocities[:, swap])
    assert check(mission, traded).ok
    said = replace(traded, word=tuple(replace(x, assignment=(1, 0, 2)) for x in traded.word))
    assert check(mission, said).ok
    wrong = replace(traded, word=tuple(replace(x, assignment=(0, 1, 2)) for x in traded.word))
    report = check(mission, wrong)
    assert "arrival" in failing_kinds(report)
    assert {"separation", "obstacles", "boundary"} & failing_kinds(report) == set()


def test_monitor_refuses_a_completely_different_mission(tmp_path: Path, good: Run,
                                                        capsys: pytest.CaptureFixture[str]
                                                        ) -> None:
    """Issue 26: `monitor --mission` with another mission only warned "different version";
    a mission whose formations, inputs or robots are not the run's is refused (exit 2),
    and an edited version of the run's own mission still gets the warning."""
    from swarmspec.cli import main

    save(good, tmp_path / "run")
    other = runs.ROOT / "specs" / "warehouse.swarm"
    assert main(["monitor", str(tmp_path / "run"), "--mission", str(other)]) == 2
    err = capsys.readouterr().err
    assert f"{other} is not the mission this run was recorded for" in err
    assert "its inputs differ" in err and "--mission FILE" in err
    edited = tmp_path / "edited.swarm"
    edited.write_text(runs.PAPER.read_text("utf-8") + "# an edit\n", "utf-8")
    assert main(["monitor", str(tmp_path / "run"), "--mission", str(edited)]) == 0
    assert "different version of the mission file" in capsys.readouterr().out


def test_monitor_numbers_robots_from_0(mission: Mission, good: Run) -> None:
    """Robot i is row i of the positions, as in every other message (issue 26)."""
    def outside(t: np.ndarray, p: np.ndarray) -> None:
        p[sample(good, 1.0), 2] = (0.02, 0.5)
    report = check(mission, runs.edit_positions(good, outside))
    assert report.of("boundary")[0].message.startswith("robot 2 at (0.020, 0.500)")


NEAR_FORMATIONS = """\
mission near_formations
workspace 3 x 1 cell 1.0
map
  H . G
end
legend
  H = home
  G = goal
end
swarm
  robots 2
  radius 0.05
  separation 0.3
  max_speed 5.0
end
formation line = (-0.2, 0) (0.2, 0)
formation ring = (-0.2, 0.022) (0.2, -0.022)
start home ring
guarantee always eventually (goal & ring)
"""
"""Two robots whose 'ring' and 'line' are 0.044 m apart under the best assignment, less than
formation_tolerance 0.05 (lint W409), as in the campaigns' two-robot missions of issue 24."""


def test_a_formation_is_judged_by_the_tolerance_not_by_the_nearest(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 24: the swarm arrives in 'ring' bent 0.030 m toward 'line' (within the
    tolerance of 'ring', but nearer 'line'): `swarmspec monitor` failed the arrival because
    'line' was nearer. It is judged against the formation it claims, by the tolerance."""
    from swarmspec.cli import main
    from swarmspec.frontend import load_text

    path = tmp_path / "near.swarm"
    path.write_text(NEAR_FORMATIONS, "utf-8")
    near = load_text(NEAR_FORMATIONS, str(path)).mission
    assert near is not None
    steps: list[runs.Step] = [((0, 0), "ring", {}), ((1, 0), "ring", {}), ((2, 0), "ring", {})]
    built = runs.build_run(near, steps)
    reached = built.word[-1].time_reached
    assert reached is not None

    def bent(dy: float) -> Path:
        """The run with both robots `dy` m nearer 'line' from their arrival in 'ring' on."""
        def edit(t: np.ndarray, p: np.ndarray) -> None:
            k = sample(built, reached)
            p[k - 2:, 0, 1] -= dy
            p[k - 2:, 1, 1] += dy
        out = tmp_path / f"bent_{dy}"
        save(runs.edit_positions(built, edit), out)
        return out

    assert main(["monitor", str(bent(0.015)), "--mission", str(path)]) == 0
    text = capsys.readouterr().out
    assert "arrival      ok" in text and "formation error <= 0.030 m (tol 0.05)" in text
    # bent 0.060 m from 'ring' it is not in 'ring' any more (and is named nearer 'line')
    assert main(["monitor", str(bent(0.03)), "--mission", str(path)]) == 1
    text = capsys.readouterr().out
    assert "formation error 0.060 m (tol 0.05), closer to 'line'" in text
