"""The feasibility stage: moves judged from their worst-case starts, the box shortcut, the
paper's prune-and-re-solve loop, and closed-loop runs of what it keeps."""

from __future__ import annotations

import math
import os
from pathlib import Path

import feasibility_record
import numpy as np
import pytest
from goldens import assert_golden
from missions import random_mission_text, random_missions

from swarmspec import monitor, pipeline
from swarmspec.abstraction import dfts, feasibility
from swarmspec.abstraction.moves import MoveChecker, Start, worst_starts
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.simulation.simulate import RandomEnvironment
from swarmspec.source import SourceFile

ROOT = Path(__file__).resolve().parent.parent

# the slow corridor of issue 10, with a settle_time to fill in
CORRIDOR = (ROOT / "specs" / "corridor_slow.swarm").read_text("utf-8") + """
control
  settle_time SETTLE
end
"""

# campaign mission 48 (benchmarks/campaign.py): a 6-robot ring whose arrival at (3, 3) can
# leave robots outside the box of the next move north, under the box of the move it came by
CAMPAIGN_48 = """mission campaign_48
workspace 8 x 6 cell 0.83
map
  . . . . . . # .
  G . . . # # . .
  . # # . . . . .
  . . . . . . . .
  # . . . # H . #
  . . . # . # . .
end
legend
  H = home
  G = goal
end
swarm
  robots 6
  radius 0.0307
  separation 0.0702
  max_speed 0.817
end
formation column = (0, -0.2194) (0, -0.1316) (0, -0.0439) (0, 0.0439) (0, 0.1316) (0, 0.2194)
formation line = (-0.3569, 0) (-0.2141, 0) (-0.0714, 0) (0.0714, 0) (0.2141, 0) (0.3569, 0)
formation ring = (0, 0.341) (-0.2953, 0.1705) (-0.2953, -0.1705) (0, -0.341) RING_REST
input battery : bool = true
start home ring
assume always (!battery & home -> next battery)
assume always (!battery & !home -> next !battery)
guarantee always eventually (goal & line)
guarantee always eventually battery
control
  settle_time 4.42
end
""".replace("RING_REST", "(0.2953, -0.1705) (0.2953, 0.1705)")


def mission_of(text: str) -> Mission:
    result = load_text(text, "t.swarm")
    assert result.mission is not None, result.diagnostics
    return result.mission


def test_a_move_is_judged_from_the_farthest_arrival() -> None:
    """The corridor of issue 10: the farthest start (0.15 m behind the centre) takes longest,
    and a settle_time that the nominal start would meet but the farthest does not drops it."""
    mission = mission_of(CORRIDOR.replace("SETTLE", "4.0"))
    checker = MoveChecker(mission)
    a, b = ((1, 0), "line"), ((2, 0), "line")
    times = {s: checker.outcome(a, b, s, None) for s in worst_starts(mission, a, b)}
    nominal = times[Start((0.0, 0.0), "none")]
    behind = times[Start((-0.999 * 0.15, 0.0), "none")]
    assert nominal is not None and behind is not None
    assert nominal.arrived is not None and behind.arrived is not None
    assert behind.arrived > nominal.arrived
    assert all(o is None or o.arrived is not None and o.arrived <= behind.arrived + 1e-9
               for o in times.values())
    between = (nominal.arrived + behind.arrived) / 2.0
    tight = mission_of(CORRIDOR.replace("SETTLE", f"{between:.3f}"))
    kept, pruned = feasibility.prune(tight, dfts.build(tight))
    failures = dict(zip(pruned.edges, pruned.failures, strict=True))
    # every move that can be entered from behind is dropped, for being too slow from there
    assert {(a, b) for a, b in failures} == {(((1, 0), "line"), ((2, 0), "line")),
                                             (((2, 0), "line"), ((1, 0), "line")),
                                             (((2, 0), "line"), ((3, 0), "line")),
                                             (((1, 0), "line"), ((0, 0), "line"))}
    assert all(f.reason == "slow" and "behind" in f.start for f in failures.values())


@pytest.mark.slow  # the QP feasibility stage on many missions
def test_the_box_shortcut_is_the_boxed_simulation() -> None:
    """Where a box's rows never bind, the free-space trajectory is the boxed one; where they
    do, the shortcut declines and the box is simulated."""
    mission = load(ROOT / "specs" / "paper_case.swarm").mission
    assert mission is not None
    checker = MoveChecker(mission)
    free, binding = 0, 0
    for a, b in dfts.build(mission).to_networkx().edges:
        if a == b:
            continue
        new = checker.box(a, b)
        for start in worst_starts(mission, a, b):
            x0 = checker.start_positions(a, start)
            if not checker.inside(a, start, new):
                continue
            direct = checker.simulate(x0, a, b, new, new)
            key = checker._key(a, b, start)
            trace = checker._free(a, b, start, key)
            shift = x0 - np.asarray(mission.grid.center(a[0])) - trace.x[0]
            from swarmspec.abstraction.moves import _relative_boxes, _replay
            replay = _replay(trace, shift, *_relative_boxes(mission.grid.center(a[0]), new,
                                                            new), mission.params.max_barrier_rate)
            if replay is None:
                binding += 1
                continue
            free += 1
            assert replay.arrived == pytest.approx(direct.outcome.arrived)
            assert replay.modes == direct.outcome.modes
            np.testing.assert_allclose(trace.x + shift + mission.grid.center(a[0]), direct.x,
                                       atol=1e-6)
    assert free > 0 and binding > 0


def test_random_arrivals_do_no_worse_than_the_worst_starts() -> None:
    """Arrivals drawn at random from the set the controller accepts arrive within the time
    the worst-case starts took (plus a sample step)."""
    mission = load(ROOT / "specs" / "corridor_shaft.swarm").mission  # the first paper map
    assert mission is not None
    checker = MoveChecker(mission)
    rng = np.random.default_rng(10)
    p = mission.params
    for a, b in [(((2, 3), "horizon"), ((3, 3), "horizon")),
                 (((3, 3), "triangle"), ((3, 3), "vertical")),
                 (((4, 3), "triangle"), ((3, 3), "triangle"))]:
        worst = max(o.arrived for s in worst_starts(mission, a, b)
                    if (o := checker.outcome(a, b, s, None)) is not None and o.arrived)
        offsets = np.asarray(mission.formation(a[1]).offsets)
        for _ in range(6):
            angle, radius = rng.uniform(0, 2 * math.pi), p.goal_tolerance * math.sqrt(
                rng.uniform())
            bend = rng.normal(0.0, 1.0, offsets.shape)
            bend -= bend.mean(axis=0)
            pair = np.max(np.linalg.norm(bend[:, None] - bend[None], axis=2))
            bend *= rng.uniform(0, 0.99 * p.formation_tolerance) / pair
            x0 = (np.asarray(mission.grid.center(a[0])) + offsets + bend
                  + radius * np.array([math.cos(angle), math.sin(angle)]))
            box = checker.box(a, b)
            if not np.all((x0 >= box[:2]) & (x0 <= box[2:])):
                continue
            run = checker.simulate(x0, a, b, box, box).outcome
            assert run.arrived is not None and run.arrived <= worst + 0.1, (a, b, run)


@pytest.mark.slow  # the QP feasibility stage on many missions
def test_the_loop_drops_a_move_that_fails_under_the_previous_box(tmp_path: Path) -> None:
    """`prune` keeps (3,3) -> (3,4) in the ring (every start inside that move's own box
    arrives); the strategy uses it after arriving from the east, and from a start outside
    the new box, under the old one, the swarm does not arrive: `verify` finds it, the loop
    drops it and synthesizes again, and the result runs clean."""
    checked = pipeline.lint_source(load_text(CAMPAIGN_48, "c48.swarm").source)
    assert checked.ok and checked.mission is not None
    mission = checked.mission
    edge = (((3, 3), "ring"), ((3, 4), "ring"))
    before = feasibility.abstract(mission, checked.dfts)
    assert edge not in before.pruned.edges
    result = pipeline.synthesize(checked)
    assert result.realizable and result.strategy is not None
    assert result.abstraction is not None and result.abstraction.feasibility_rounds >= 1
    strategy = result.strategy
    assert not any(strategy.outputs[n] == edge[1] and strategy.outputs[m] == edge[0]
                   for m in range(strategy.size) for n in strategy.successors(m))
    sim = pipeline.simulate(mission, result.strategy, RandomEnvironment(48), tmp_path,
                            duration=40.0, dt=0.01)
    assert sim.report.ok and sim.run.qp_failures == 0, monitor.render_table(sim.report)


def test_arrival_boxes_follow_the_strategy() -> None:
    """At the start the stay's box, after a move that move's box, a stay keeps what it had."""
    mission = mission_of(CORRIDOR.replace("SETTLE", "4.0"))
    check = feasibility.Feasibility(mission)
    s0, s1, s2 = ((0, 0), "line"), ((1, 0), "line"), ((2, 0), "line")

    class Chain:
        outputs = (s0, s1, s1, s2)
        initial = (((0, 0), 0),)

        def successors(self, node: int) -> tuple[int, ...]:
            return ((1,), (2,), (3,), (3,))[node]

    boxes = feasibility.arrival_boxes(check, Chain())
    box = check.checker.box
    assert boxes[0] == {box(s0, s0)}
    assert boxes[1] == boxes[2] == {box(s0, s1)}
    assert boxes[3] == {box(s1, s2)}


@pytest.mark.slow  # the QP feasibility stage on many missions
@pytest.mark.parametrize("spec", ["paper_case", "warehouse", "search_rescue"])
def test_no_move_of_the_shipped_specs_fails(spec: str) -> None:
    mission = load(ROOT / "specs" / f"{spec}.swarm").mission
    assert mission is not None
    _, pruned = feasibility.feasible_dfts(mission)
    assert pruned.edges == ()


@pytest.mark.slow  # closed-loop runs of random missions
def test_random_missions_run_clean_in_closed_loop(tmp_path: Path) -> None:
    """Synthesized controllers of random missions pass the monitor with no QP stop."""
    realizable = 0
    for seed, mission in random_missions(30, first_seed=100):
        checked = pipeline.lint_source(load_text(random_mission_text(seed)).source)
        result = pipeline.synthesize(checked)
        if not result.realizable or result.strategy is None or not result.strategy.initial:
            continue
        realizable += 1
        sim = pipeline.simulate(mission, result.strategy, RandomEnvironment(seed=seed),
                                tmp_path / str(seed), duration=20.0, dt=0.01)
        report = monitor.check(mission, sim.run, require_liveness=False)
        assert report.ok and sim.run.qp_failures == 0, (seed, monitor.render_table(report))
        if realizable == 8:
            break
    assert realizable == 8


def test_moves_grouped_by_their_surroundings_share_one_box() -> None:
    """`prune` asks `move_box` once per group of moves with the same blocked cells around
    them: every move of a group has that box, relative to its cell."""
    from swarmspec.abstraction.feasibility import _by_surroundings, _Moves

    rng = np.random.default_rng(3)
    rows = [" ".join("#" if rng.random() < 0.15 else "." for _ in range(16)) for _ in range(16)]
    text = (ROOT / "specs" / "paper_case.swarm").read_text()
    start, end = text.index("map\n"), text.index("end\n\nlegend")
    text = text[:start] + "map\n" + "\n".join(rows) + "\n" + text[end:]
    text = text.replace("workspace 5 x 5", "workspace 16 x 16").replace(
        "only horizon in corridor\nonly vertical in shaft\n", "").replace(
        "start home vertical", "start (0,0) vertical")
    big = load_text(text, "big.swarm").mission
    missions = [m for _, m in random_missions(15)] + ([big] if big is not None else [])
    assert big is not None
    for mission in missions:
        d = dfts.build(mission)
        size = mission.grid.cell_size
        move_box = MoveChecker(mission).box  # the controller's boxes
        for kind, f, k, cells in _Moves.kinds(d):
            cs, rs = np.nonzero(cells)
            groups = _by_surroundings(mission, d, kind, f, k, cs, rs)
            # the signature names the group (the outcome store keys verdicts by it)
            assert len({around for _, _, around in groups}) == len(groups)
            for first, same, _ in groups:
                boxes = set()
                for i in same:
                    a, b = _Moves.ends(d, kind, f, k, int(cs[i]), int(rs[i]))
                    x0, y0, x1, y1 = move_box(a, b)
                    cx, cy = int(cs[i]) * size, int(rs[i]) * size
                    boxes.add(tuple(round(v, 9) for v in (x0 - cx, y0 - cy, x1 - cx, y1 - cy)))
                assert len(boxes) == 1, (mission.name, kind, f, k, first)


def test_a_switch_between_two_names_for_one_shape_is_kept() -> None:
    """Found by the grammar fuzzer: two formations with the same offsets made the switch
    between them arrive before its first step, and the box shortcut indexed an empty trace
    (IndexError out of `check`)."""
    text = """mission twins
workspace 3 x 1 cell 1.0
swarm
  robots 2
end
formation a = (-0.2, 0) (0.2, 0)
formation b = (-0.2, 0) (0.2, 0)
start (0,0) a
region far = cells (2,0)
guarantee always eventually (b & far)
"""
    checked = pipeline.lint_source(SourceFile("twins.swarm", text))
    assert checked.ok, checked.diagnostics
    result = pipeline.synthesize(checked)
    assert result.realizable


GOLDEN = ROOT / "tests" / "golden" / "feasibility"


@pytest.mark.slow  # the QP feasibility stage on many missions
@pytest.mark.parametrize("name,text", feasibility_record.missions(),
                         ids=[name for name, _ in feasibility_record.missions()])
def test_the_stage_decides_as_before_it_was_made_faster(name: str, text: str,
                                                       update_goldens: bool) -> None:
    """The moves dropped (before and after synthesis), the start each failed from and why,
    and the verdict, as recorded in tests/golden/feasibility/ before the stage's caches."""
    path = GOLDEN / f"{name.removesuffix('.swarm')}.json"
    got = feasibility_record.dump(feasibility_record.record(text, name))
    assert_golden(path, got, update_goldens, f"{name}: the feasibility stage's decisions")


@pytest.mark.slow  # the QP feasibility stage on many missions
def test_the_stage_uses_scipys_assignment_without_importing_scipy_optimize() -> None:
    """The benchmark's switches need linear_sum_assignment (symmetric formations tie at the
    nearest slots); the stage loads it alone, and it is scipy.optimize's very function."""
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from swarmspec import pipeline\n"
        "from swarmspec.abstraction import feasibility\n"
        "from swarmspec.controller import runtime\n"
        f"checked = pipeline.lint_file({str(ROOT / 'specs' / 'warehouse.swarm')!r})\n"
        "calls = []\n"
        "solve = runtime._linear_sum_assignment()\n"
        "runtime._linear_sum_assignment = lambda: lambda c: calls.append(1) or solve(c)\n"
        "feasibility.abstract(checked.mission, checked.dfts)\n"
        "assert calls, 'no switch needed an assignment'\n"
        "assert 'scipy.optimize' not in sys.modules, 'scipy.optimize imported'\n"
        "import scipy.optimize\n"
        "assert solve is scipy.optimize.linear_sum_assignment\n")
    # the store off: answers read from it would need no simulation, hence no assignment
    env = {**os.environ, "SWARMSPEC_FEASIBILITY_STORE": "off"}
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                         timeout=120, env=env)
    assert run.returncode == 0, run.stderr
