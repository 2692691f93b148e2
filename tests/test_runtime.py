"""The controller API of ../shared/design/controller-api.md, bullet by bullet, on real modules."""

from __future__ import annotations

from pathlib import Path
from types import ModuleType
from typing import Protocol

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from missions import random_missions

from swarmspec.abstraction import dfts
from swarmspec.abstraction.moves import MoveChecker
from swarmspec.codegen import render as codegen
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.simulation.simulate import import_file
from swarmspec.synthesis import synthesize

ROOT = Path(__file__).resolve().parent.parent


def build_module(tmp_path: Path, mission_path: Path | None = None, text: str | None = None,
                 name: str = "ctl_under_test") -> ModuleType:
    result = load(mission_path) if mission_path else load_text(text or "", "t.swarm")
    assert result.mission is not None, result.diagnostics
    synthesis = synthesize(result.mission)
    assert synthesis.strategy is not None
    out = tmp_path / f"{name}.py"
    out.write_text(codegen.render_module(result.mission, synthesis.strategy, module_name=name,
                                         source_file="t.swarm"), "utf-8")
    return import_file(out)  # the whole module: the tests read more than the simulator


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> ModuleType:
    return build_module(tmp_path_factory.mktemp("paper"), ROOT / "specs" / "paper_case.swarm")


def test_module_level_names(paper: ModuleType) -> None:
    m = paper.MISSION
    assert set(m) >= {"name", "grid", "regions", "formations", "inputs", "start", "params"}
    columns, rows, cell = m["grid"]  # the contract's (columns, rows, cell)
    assert (columns, rows, cell) == (5, 5, 1.0)
    assert m["regions"]["home"] == [[0, 0]]
    assert m["formations"]["triangle"] == [[0.0, 0.8], [-0.6, -0.4], [0.6, -0.4]]
    assert m["inputs"] == {"battery": [False, True]}
    text = (ROOT / "specs" / "paper_case.swarm").read_bytes()
    import hashlib
    assert paper.SOURCE_SHA256 == hashlib.sha256(text).hexdigest()
    assert issubclass(paper.AssumptionViolation, Exception)


def test_start_positions_are_the_start_cell_plus_offsets(paper: ModuleType) -> None:
    ctl = paper.Controller()
    assert ctl.robots == 3
    p0 = ctl.start_positions()
    assert p0.shape == (3, 2)
    np.testing.assert_allclose(p0, np.array([[0.5, 0.07], [0.5, 0.43], [0.5, 1.0]]))


def test_reset_sets_the_initial_state(paper: ModuleType) -> None:
    ctl = paper.Controller()
    ctl.reset(ctl.start_positions(), {"battery": True})
    assert ctl.state == ((0, 0), "vertical")
    assert ctl.target == ((0, 0), "vertical")
    assert ctl.stats["abstract_steps"] == 0


@pytest.mark.parametrize("positions, message", [
    (np.zeros((2, 2)), "shape"),
    (np.full((3, 2), np.nan), "finite"),
    ("nonsense", "array"),
    (np.array([[3.5, 3.5], [3.5, 3.6], [3.5, 3.4]]), "starts in"),
])
def test_reset_rejects_bad_positions(paper: ModuleType, positions: object, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        paper.Controller().reset(positions, {"battery": True})


@pytest.mark.parametrize("inputs, message", [
    ({"batery": True}, "unknown input 'batery'"),
    ({}, "missing input 'battery'"),
    ({"battery": "yes"}, "input 'battery' is a bool"),
    ({"battery": 1}, "input 'battery' is a bool"),
    (["battery"], "dict"),
])
def test_bad_inputs_raise_value_error_naming_them(paper: ModuleType, inputs: object,
                                                  message: str) -> None:
    ctl = paper.Controller()
    with pytest.raises(ValueError, match=message):
        ctl.reset(ctl.start_positions(), inputs)
    ctl.reset(ctl.start_positions(), {"battery": True})
    with pytest.raises(ValueError, match=message):
        ctl.step(ctl.start_positions(), inputs)


def test_step_is_a_bounded_feedback_law_that_follows_the_strategy(paper: ModuleType) -> None:
    ctl = paper.Controller()
    x = ctl.start_positions()
    ctl.reset(x, {"battery": True})
    visited = set()
    for _ in range(3000):
        u = ctl.step(x, {"battery": True})
        assert u.shape == (3, 2)
        assert np.all(np.hypot(u[:, 0], u[:, 1]) <= 5.0 + 1e-9)
        x = x + 0.01 * u
        visited.add(ctl.state)
    assert ((3, 3), "triangle") in visited, "the swarm never reached the goal in triangle"
    assert ctl.stats["abstract_steps"] >= 6
    assert ctl.stats["qp_solves"] == 3000
    assert ctl.stats["qp_failures"] == 0
    assert ctl.stats["certified"] + ctl.stats["uncertified"] + ctl.stats["fallbacks"] == 3000
    assert sorted(ctl.assignment) == [0, 1, 2]
    # A feedback law: the same positions give the same command.
    again = paper.Controller()
    again.reset(ctl.start_positions(), {"battery": True})
    p = ctl.start_positions() + 0.01
    np.testing.assert_array_equal(again.step(p, {"battery": True}),
                                  again.step(p, {"battery": True}))


def test_inputs_are_only_read_when_the_target_is_reached(paper: ModuleType) -> None:
    ctl = paper.Controller()
    x = ctl.start_positions()
    ctl.reset(x, {"battery": True})
    ctl.step(x, {"battery": True})  # reached the start: takes the first move
    target = ctl.target
    far = x + np.array([0.0, 0.0])  # not at the new target unless it is a pure stay
    if ctl.at_target(far):
        pytest.skip("first move is a stay")
    ctl.step(far, {"battery": False})
    assert ctl.target == target


class Held(Protocol):
    """What the tests read of a generated Controller after a run (its class is the generated
    module's own copy of swarmspec.controller.runtime.SwarmController)."""

    stats: dict[str, int]
    violations: list[str]


def drive_home_with_flat_battery(module: ModuleType, mode: str) -> Held:
    """Drain the battery away from home, then claim it recharged before reaching home."""
    ctl = module.Controller(on_assumption_violation=mode)
    x = ctl.start_positions()
    ctl.reset(x, {"battery": True})
    battery = True
    for _ in range(4000):
        if ctl.at_target(x) and ctl.state is not None and ctl.state[0] != (0, 0):
            # Away from home: drain, then (illegally) restore it while still away.
            battery = not battery
        x = x + 0.01 * ctl.step(x, {"battery": battery})
    held: Held = ctl
    return held


BROKEN = ("break the assumption 'always (!battery & !home -> next !battery)' "
          "(t.swarm:55:1) in state")
"""What the paper case's controller says when the battery comes back away from home: the
assumption, and where it is written."""


def test_assumption_violation_names_the_assumption_and_its_line(paper: ModuleType) -> None:
    with pytest.raises(paper.AssumptionViolation) as caught:
        drive_home_with_flat_battery(paper, "raise")
    assert BROKEN in str(caught.value)


def test_hold_mode_records_violations_and_keeps_going(paper: ModuleType) -> None:
    ctl = drive_home_with_flat_battery(paper, "hold")
    assert ctl.stats["assumption_violations"] > 0
    assert ctl.violations and BROKEN in ctl.violations[0]


def test_initial_inputs_name_the_declared_value_they_break(tmp_path: Path) -> None:
    text = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
    module = build_module(tmp_path, text=text, name="initial_broken")
    ctl = module.Controller()
    with pytest.raises(module.AssumptionViolation,
                       match=r"initial inputs \{'battery': False\} break the assumption "
                             r"'input battery starts true' \(t\.swarm:50:1\)"):
        ctl.reset(ctl.start_positions(), {"battery": False})


def test_bad_option_is_a_value_error(paper: ModuleType) -> None:
    with pytest.raises(ValueError, match="on_assumption_violation"):
        paper.Controller(on_assumption_violation="ignore")
    with pytest.raises(ValueError, match="unknown controller option 'sovler'"):
        paper.Controller(sovler="osqp")


@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")
def test_qp_failure_gives_a_stop_command_and_a_count(paper: ModuleType) -> None:
    ctl = paper.Controller(on_assumption_violation="hold")
    x = ctl.start_positions()
    ctl.reset(x, {"battery": True})
    # Coordinates so large that every barrier value overflows: no solver can solve that QP
    # (and the swarm is far off its path, which "hold" records instead of raising).
    huge = np.full((3, 2), 1e200) + np.arange(6).reshape(3, 2)
    u = ctl.step(huge, {"battery": True})
    np.testing.assert_array_equal(u, np.zeros((3, 2)))
    assert ctl.stats["qp_failures"] == 1
    assert ctl.violations == ["the swarm's centroid (1e+200, 1e+200) is outside the workspace, "
                              "off its move from (0, 0) to (0, 0)"]


def test_enum_inputs_and_other_solvers(tmp_path: Path) -> None:
    text = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
    text = text.replace("input battery : bool = true",
                        "input battery : bool = true\ninput mode : {idle, scan}")
    module = build_module(tmp_path, text=text, name="enum_ctl")
    for solver in ("daqp", "qpoases"):
        ctl = module.Controller(solver=solver)
        x = ctl.start_positions()
        ctl.reset(x, {"battery": True, "mode": "scan"})
        for _ in range(200):
            x = x + 0.01 * ctl.step(x, {"battery": True, "mode": "idle"})
        assert ctl.stats["qp_failures"] == 0, solver
        assert ctl.stats["abstract_steps"] >= 1, solver
    with pytest.raises(ValueError, match="'mode' must be one of 'idle', 'scan'"):
        ctl.step(x, {"battery": True, "mode": "dance"})


def assert_every_move_fits_the_box(mission: Mission) -> None:
    """The DFTS and the controller agree: for every edge, the QP's box holds both nominal
    configurations and no robot whose centre is in it can touch an obstacle or the wall."""
    radius, size = mission.params.radius, mission.grid.cell_size
    refinement = MoveChecker(mission).refinement  # the controller's own boxes
    for a, b in dfts.build(mission).to_networkx().edges:
        x0, y0, x1, y1 = refinement.move_box(a, b)
        for state in (a, b):
            points = refinement.nominal(state)
            assert np.all(points >= (x0 - 1e-9, y0 - 1e-9)), (a, b)
            assert np.all(points <= (x1 + 1e-9, y1 + 1e-9)), (a, b)
        lo, hi = (x0 - radius, y0 - radius), (x1 + radius, y1 + radius)
        assert lo[0] >= -1e-9 and lo[1] >= -1e-9
        assert hi[0] <= mission.grid.width + 1e-9 and hi[1] <= mission.grid.height + 1e-9
        for c, r in mission.grid.obstacles:
            overlap_x = min(hi[0], (c + 1) * size) - max(lo[0], c * size)
            overlap_y = min(hi[1], (r + 1) * size) - max(lo[1], r * size)
            assert overlap_x <= 1e-9 or overlap_y <= 1e-9, (a, b, (c, r))


@pytest.mark.parametrize("spec", sorted((ROOT / "specs").glob("*.swarm")), ids=lambda p: p.name)
def test_every_abstract_move_fits_in_the_controllers_box(spec: Path) -> None:
    mission = load(spec).mission
    assert mission is not None
    assert_every_move_fits_the_box(mission)


@pytest.mark.slow  # closed loops of the controller
def test_every_move_of_random_missions_fits_the_box() -> None:
    count = 0
    for _, mission in random_missions(40):
        assert_every_move_fits_the_box(mission)
        count += 1
    assert count >= 30


def test_program_reads_its_decision_tables(paper: ModuleType) -> None:
    p = paper.PROGRAM
    assert p.valuations == ((False,), (True,))  # listed on demand only, never stored
    assert p.initial == ((0, 0, 1, 0),)  # (column, row, valuation index, node)
    assert p.initial_node((0, 0), (1,)) == 0 and p.initial_node((0, 0), (0,)) is None
    assert p.admissible(None, None, (0, 0)) == [(1,)]
    for node in range(len(p.outputs)):
        for entered in ((0,), (1,)):
            allowed = [w for w in ((0,), (1,))
                       if p.next_node(node, entered, w) != paper.NOT_ADMISSIBLE]
            assert p.admissible(node, entered) == allowed
    # reached at home with an empty battery: it comes back (the paper's first assumption)
    seen, todo = {(0, (1,))}, [(0, (1,))]
    while todo:
        node, entered = todo.pop()
        for w in p.admissible(node, entered):
            pair = (p.next_node(node, entered, w), w)
            if pair not in seen:
                seen.add(pair)
                todo.append(pair)
    home_empty = [n for n, e in seen if p.outputs[n][:2] == (0, 0) and e == (0,)]
    assert home_empty and all(p.admissible(n, (0,)) == [(1,)] for n in home_empty)


def test_the_controller_remembers_the_inputs_it_entered_a_node_with(paper: ModuleType) -> None:
    ctl = paper.Controller()
    x = ctl.start_positions()
    ctl.reset(x, {"battery": True})
    assert ctl.admissible_inputs() == [{"battery": False}, {"battery": True}]
    battery = True
    for _ in range(2000):  # leave home, then the battery runs out: it must stay empty
        if ctl.at_target(x) and ctl.state[0] != (0, 0):
            battery = False
        x = x + 0.01 * ctl.step(x, {"battery": battery})
        if not battery:
            break
    assert ctl.state[0] != (0, 0) and not battery
    assert ctl.admissible_inputs() == [{"battery": False}]


@pytest.mark.slow  # closed loops of the controller
def test_every_solve_says_whether_the_certificate_held(tmp_path: Path) -> None:
    """The slow corridor: the moves start 1.15 m from the next centre, where the certificate
    needs more than max_speed, so part of each move runs uncertified; the paper's rows give
    no solution there, the fallback steps in, and nothing stops."""
    module = build_module(tmp_path, ROOT / "specs" / "corridor_slow.swarm", name="slow_ctl")
    for clf, fallback in (("split", False), ("paper", True)):
        ctl = module.Controller(clf=clf)
        x = ctl.start_positions()
        ctl.reset(x, {"battery": True})
        modes = []
        for _ in range(1500):
            x = x + 0.01 * ctl.step(x, {"battery": True})
            modes.append(module.qp_mode(ctl.last_qp))
        s = ctl.stats
        assert s["qp_failures"] == 0 and s["abstract_steps"] >= 4, (clf, s)
        assert s["certified"] > 0 and (s["fallbacks"] > 0) == fallback, (clf, s)
        assert s["uncertified"] + s["fallbacks"] > 0, (clf, s)
        assert [s[k] for k in ("certified", "uncertified", "fallbacks")] == [
            modes.count(m) for m in (0, 1, 2)]
    from swarmspec.record import QP_MODES
    assert tuple(module.QP_MODES) == QP_MODES


# -- the robot-to-slot assignment (issue 11) ----------------------------------------------

def _cost(x: np.ndarray, slots: np.ndarray, assignment: tuple[int, ...]) -> float:
    rel, centred = x - x.mean(axis=0), slots - slots.mean(axis=0)
    return float(sum(np.sum((rel[i] - centred[k]) ** 2) for i, k in enumerate(assignment)))


@pytest.mark.slow  # closed loops of the controller
@settings(max_examples=80, deadline=None)
@given(st.integers(2, 6), st.integers(0, 10_000))
def test_the_assignment_is_shortest_and_its_paths_do_not_cross(robots: int, seed: int) -> None:
    """Least total squared distance (no permutation does better), translation invariant,
    and c-cyclically monotone: for every pair <x_i - x_j, y_i - y_j> >= 0, so the robots'
    straight paths to their slots never cross and keep a positive distance."""
    from itertools import permutations

    from swarmspec.controller.runtime import slot_assignment

    rng = np.random.default_rng(seed)
    x, slots = rng.normal(size=(robots, 2)), rng.normal(size=(robots, 2))
    identity = tuple(range(robots))
    got = slot_assignment(x, slots, identity)
    assert sorted(got) == list(identity)
    best = min(_cost(x, slots, p) for p in permutations(identity))
    assert _cost(x, slots, got) <= best + 1e-9
    assert slot_assignment(x + (3.0, -2.0), slots, identity) == got
    rel, centred = x - x.mean(axis=0), slots - slots.mean(axis=0)
    y = centred[list(got)]
    for i in range(robots):
        for j in range(i + 1, robots):
            assert np.dot(rel[i] - rel[j], y[i] - y[j]) >= -1e-9
    # robots on their slots keep them; a formation reached in any numbering is kept
    assert slot_assignment(slots + 1.0, slots, identity) == identity
    shuffled = tuple(int(k) for k in rng.permutation(robots))
    assert slot_assignment(slots[list(shuffled)], slots, shuffled) == shuffled


@pytest.mark.slow  # closed loops of the controller
def test_the_triangle_apex_goes_to_the_top_of_the_column(tmp_path: Path) -> None:
    """Triangle -> vertical at the goal of the corridor-and-shaft map (the battery runs low
    there, the swarm heads home down the shaft): the apex (slot 0 of the triangle) takes
    the column's top slot (2) instead of crossing down to slot 0 between the other two."""
    shaft = build_module(tmp_path, ROOT / "specs" / "corridor_shaft.swarm")
    ctl = shaft.Controller()
    x = ctl.start_positions()
    battery = True
    ctl.reset(x, {"battery": battery})
    history = [(ctl.target, ctl.assignment)]
    for _ in range(3000):
        if ctl.at_target(x):  # the environment: low at the goal, recharged at home
            if ctl.target == ((3, 3), "triangle"):
                battery = False
            elif ctl.target[0] == (0, 0):
                battery = True
        x = x + 0.01 * ctl.step(x, {"battery": battery})
        if ctl.target != history[-1][0]:
            history.append((ctl.target, ctl.assignment))
    switches = [(s1, s2) for (t1, s1), (t2, s2) in zip(history, history[1:], strict=False)
                if t1[1] == "triangle" and t2[1] == "vertical"]
    assert switches, history
    for before, after in switches:
        assert after[before.index(0)] == 2, (before, after)


# -- the controller checks what it is given (issue 12) -------------------------------------

GUARD = """mission guard
workspace 3 x 2 cell 1.0
map
  . . .
  H # .
end
legend
  H = home
end
swarm
  robots 2
  radius 0.05
  separation 0.3
  max_speed 2.0
end
formation pair = (-0.2, 0) (0.2, 0)
start home pair
guarantee always eventually home
"""


@pytest.fixture(scope="module")
def guard(tmp_path_factory: pytest.TempPathFactory) -> ModuleType:
    return build_module(tmp_path_factory.mktemp("guard"), text=GUARD, name="guard_ctl")


@pytest.mark.parametrize("positions, message", [
    ([[0.3, 0.5], [1.2, 0.5]], r"robot 1 at \(1.200, 0.500\) is inside obstacle cell \(1, 0\)"),
    ([[0.3, 0.5], [0.98, 0.5]], r"robot 1 at \(0.980, 0.500\) overlaps obstacle cell \(1, 0\)"),
    ([[0.02, 0.5], [0.7, 0.5]], r"robot 0 at \(0.020, 0.500\) leaves the workspace"),
    ([[0.45, 0.5], [0.55, 0.5]], "robots 0 and 1 are 0.100 m apart; the mission's separation"),
    ([[0.5, 0.5], [0.5, 0.5]], "robots 0 and 1 are 0.000 m apart"),
    (np.array([[0.3, 0.5], [0.7, 0.5]]) + 1j, "real numbers in metres; got an array of complex"),
    (np.ones((2, 2), dtype=bool), "real numbers in metres; got an array of bool"),
    ([[0.3, None], [0.7, 0.5]], "real numbers in metres; got an array of object"),
])
def test_reset_checks_every_robot_and_every_pair(guard: ModuleType, positions: object,
                                                 message: str) -> None:
    with pytest.raises(ValueError, match=message):
        guard.Controller().reset(positions, {})


def test_reset_accepts_measured_positions_within_the_tolerance(guard: ModuleType) -> None:
    ctl = guard.Controller()
    x = ctl.start_positions()
    np.testing.assert_allclose(x, [[0.3, 0.5], [0.7, 0.5]])
    ctl.reset(x + [[0.0, 5e-4], [-5e-4, 0.0]], {})
    ctl.reset([[0.3, 0.5], [0.9496, 0.5]], {})  # 0.4 mm into the obstacle: measurement noise
    ctl.reset(np.array([[0, 0], [1, 1]]) * 0 + np.array([[0.3, 0.5], [0.7, 0.5]]), {})


@pytest.mark.parametrize("override, message", [
    ({"robots": 5}, "robots=5 changes what synthesis verified: the mission was checked with "
                    "robots = 2; set it in the .swarm file and recompile"),
    ({"separation": 10}, "separation=10 changes what synthesis verified"),
    ({"goal_tolerance": 100}, "goal_tolerance=100 changes what synthesis verified"),
    ({"max_speed": 9.0}, "max_speed=9.0 changes what synthesis verified"),
    ({"max_speed": "fast"}, "max_speed must be a number; got 'fast'"),
    ({"slack_weight": -1.0}, "slack_weight must be >= 0 and <= 1,000,000; got -1.0"),
])
def test_overrides_are_checked_and_may_not_undo_what_was_verified(
        guard: ModuleType, override: dict[str, object], message: str) -> None:
    with pytest.raises(ValueError, match=message):
        guard.Controller(**override)


def test_overrides_that_keep_the_verified_closed_loop_are_accepted(guard: ModuleType) -> None:
    for override in ({"max_speed": 2.0}, {"solver": "qpoases"}, {"clf": "paper"},
                     {"on_assumption_violation": "hold"}):
        guard.Controller(**override)


def test_a_swarm_pushed_off_its_path_raises_or_is_steered_back(guard: ModuleType) -> None:
    ctl = guard.Controller()
    x = ctl.start_positions()
    ctl.reset(x, {})
    with pytest.raises(guard.OffPath, match=r"centroid \(0.500, 1.500\) is in cell \(0, 1\), "
                                            r"off its move from \(0, 0\) to \(0, 0\)"):
        ctl.step(x + [0.0, 1.0], {})
    assert issubclass(guard.OffPath, guard.AssumptionViolation)
    held = guard.Controller(on_assumption_violation="hold")
    held.reset(x, {})
    y = x + [0.0, 1.0]
    for _ in range(400):
        y = y + 0.01 * held.step(y, {})
    assert held.violations[0].startswith("the swarm's centroid (0.500, 1.500) is in cell (0, 1)")
    assert held.program.workspace.cell_of(y.mean(axis=0)) == (0, 0)
    assert held.stats["qp_failures"] == 0


arrays: st.SearchStrategy[np.ndarray | list[list[float]]] = st.one_of(
    hnp.arrays(st.sampled_from([np.float64, np.float32, np.int64, np.bool_, np.complex128]),
               st.sampled_from([(2, 2), (3, 2), (2, 3), (2,), ()])),
    st.lists(st.lists(st.floats(-1.0, 4.0, allow_nan=False), min_size=2, max_size=2),
             min_size=2, max_size=2))


@pytest.mark.slow  # thousands of fuzzed controller inputs
@settings(max_examples=150, deadline=None)
@given(positions=arrays)
@pytest.mark.filterwarnings("ignore:overflow:RuntimeWarning")  # positions of 1e19 m
def test_any_array_is_refused_with_a_value_error_or_gets_a_bounded_command(
        guard: ModuleType, positions: object) -> None:
    ctl = guard.Controller(on_assumption_violation="hold")
    try:
        ctl.reset(positions, {})
    except ValueError:
        pass
    ctl.reset(ctl.start_positions(), {})
    try:
        u = ctl.step(positions, {})
    except ValueError:
        return
    assert u.shape == (2, 2) and np.isfinite(u).all()
    assert np.all(np.linalg.norm(u, axis=1) <= 2.0 + 1e-9)


# Commands of a recorded 15 s run (1500 steps of 10 ms, battery true) as sha256 of their
# bytes, recorded before issue 25 cut the per-step Python: the cut changed no bit of them.
# A deliberate change of the QP's rows or of the runtime changes these.
RECORDED_RUNS = {
    ("paper_case", "split"): "63ddbd425703e48904642b9517eaca2be8e84c1a9269d73490fffc54f9c907aa",
    ("paper_case", "paper"): "94c6441a697d485366ea5e3c428d4f1a0dc5c0b7bce825f1a95beeca7e1c1eb1",
    ("paper_case_crazyflie", "split"):
        "2d9425a400713be9f15fc31cb5483b9a6e460527c983beb96d79000185c424af",
    ("paper_case_crazyflie", "paper"):
        "d36f581fad59cb9587c575c5d9e75534d158d9353d14f208a9a6725eb0703fd0",
}


@pytest.fixture(scope="module")
def replay_modules() -> dict[str, ModuleType]:
    """Each spec's controller module, built once for all its replays."""
    return {}


@pytest.mark.parametrize("spec, clf", [
    pytest.param(spec, clf, marks=[pytest.mark.slow] if "crazyflie" in spec else [])
    for spec, clf in sorted(RECORDED_RUNS)])  # the Crazyflie's check takes about a minute
def test_a_recorded_run_replays_bit_for_bit(tmp_path: Path, replay_modules: dict[str, ModuleType],
                                            spec: str, clf: str) -> None:
    """The r = 3 controller's commands are those recorded, bit for bit: with the paper's
    rows and the default ones, on the paper case and with the Crazyflie's model (lag and
    acceleration bound: the uncertified stage and the fallback run too)."""
    import hashlib

    if spec not in replay_modules:
        replay_modules[spec] = build_module(tmp_path, ROOT / "specs" / f"{spec}.swarm",
                                            name=f"replay_{spec}")
    ctl = replay_modules[spec].Controller(clf=clf)
    x = ctl.start_positions()
    inputs = {"battery": True}
    ctl.reset(x, inputs)
    commands = []
    for _ in range(1500):
        u = ctl.step(x, inputs)
        commands.append(u.copy())
        x = x + 0.01 * u
    digest = hashlib.sha256(np.array(commands).tobytes()).hexdigest()
    assert digest == RECORDED_RUNS[spec, clf], ctl.stats
