"""Control refinement QP (swarmspec/controller/qp.py): convergence, safety, failures, solvers."""

import ast
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict, Unpack

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from swarmspec.controller import qp as qpmod
from swarmspec.controller.params import PER_ROBOT_FROM, QP_SOLVERS, QpParams
from swarmspec.controller.program import Workspace
from swarmspec.controller.qp import (
    FormationQp,
    box_halfplanes,
    disc_obstacle,
    ellipse_region,
    formation_pairs,
    reached,
)

QP_FILE = Path(qpmod.__file__)
DT = 0.01
SPEED = 5.0
SEPARATION = 0.2
RADIUS = 0.05
D_G = 0.15
D_F = 0.05

HORIZON = np.array([[-0.35, 0.0], [0.0, 0.0], [0.35, 0.0]])
VERTICAL = np.array([[0.0, -0.35], [0.0, 0.0], [0.0, 0.35]])
TRIANGLE = np.array([[-0.3, -0.3 / math.sqrt(3)], [0.3, -0.3 / math.sqrt(3)],
                     [0.0, 0.6 / math.sqrt(3)]])
FORMATIONS = (HORIZON, VERTICAL, TRIANGLE)


class QpSettings(TypedDict, total=False):
    """Keyword arguments of QpParams (the fields these tests set)."""

    robots: int
    radius: float
    separation: float
    max_speed: float
    settle_time: float
    mu: float
    goal_tolerance: float
    formation_tolerance: float
    slack_weight: float
    solver: str
    clf: str
    pairs: str
    local_radius: float | None
    local_pairs: int | None
    decomposition: str
    neighbours: int
    halfplanes: int
    ellipses: int


class SolveOptions(TypedDict, total=False):
    """Keyword arguments of FormationQp.solve."""

    halfplanes: Sequence[Sequence[float]] | None
    ellipses: Sequence[Sequence[float]] | None


def params(**kw: Unpack[QpSettings]) -> QpParams:
    base: QpSettings = dict(robots=3, max_speed=SPEED, separation=SEPARATION, radius=RADIUS,
                            goal_tolerance=D_G, formation_tolerance=D_F)
    base.update(kw)
    return QpParams(**base)


@dataclass
class Run:
    """A closed-loop simulation x += dt u."""

    reached_at: float | None = None
    delta1_max: float = -math.inf
    min_distance: float = math.inf
    max_speed: float = 0.0
    failures: int = 0
    statuses: list[str] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)


def pair_distances(x: np.ndarray) -> np.ndarray:
    i, j = np.triu_indices(len(x), 1)
    distances: np.ndarray = np.linalg.norm(x[i] - x[j], axis=1)
    return distances


def simulate(qp: FormationQp, x0: np.ndarray, waypoint: np.ndarray, offsets: np.ndarray,
             seconds: float, box: tuple[float, float, float, float] | None = None,
             ellipses: Sequence[Sequence[float]] | None = None, stop: bool = True) -> Run:
    run = Run()
    x = np.array(x0, dtype=float)
    p = qp.params
    goal = (float(waypoint[0]), float(waypoint[1]))  # the (x, y) the QP API takes
    run.min_distance = float(pair_distances(x).min()) if len(x) > 1 else math.inf
    for k in range(int(round(seconds / DT)) + 1):
        run.states.append(x.copy())
        if run.reached_at is None and reached(x, goal, offsets, p.goal_tolerance,
                                              p.formation_tolerance):
            run.reached_at = k * DT
            if stop:
                break
        res = qp.solve(x, goal, offsets, box, ellipses=ellipses)
        assert res.u.shape == x.shape
        speed = float(np.max(np.hypot(res.u[:, 0], res.u[:, 1])))
        run.max_speed = max(run.max_speed, speed)
        if res.ok:
            run.delta1_max = max(run.delta1_max, res.delta1)
        else:
            run.failures += 1
            run.statuses.append(res.status)
            assert np.all(res.u == 0.0)
        x = x + DT * res.u
        if len(x) > 1:
            run.min_distance = min(run.min_distance, float(pair_distances(x).min()))
    return run


def random_start(rng: np.random.Generator, spread: float = 0.45) -> np.ndarray:
    while True:
        x = rng.uniform(-spread, spread, (3, 2))
        if pair_distances(x).min() >= 0.3:
            return x


# -- fixed-time convergence and safety ---------------------------------------------------

@pytest.mark.slow  # closed loops of the QP
@pytest.mark.parametrize("settle_time", [1.0, 4.0, 10.0])
def test_fixed_time_convergence(settle_time: float) -> None:
    qp = FormationQp(params(settle_time=settle_time))
    rng = np.random.default_rng(int(settle_time * 7))
    guaranteed = 0
    for k in range(20):
        x0 = random_start(rng)
        angle = rng.uniform(0.0, 2.0 * math.pi)
        waypoint = x0.mean(axis=0) + rng.uniform(0.3, 1.2) * np.array(
            [math.cos(angle), math.sin(angle)])
        offsets = FORMATIONS[k % 3]
        run = simulate(qp, x0, waypoint, offsets, 1.05 * settle_time)
        assert run.failures == 0, run.statuses[:3]
        assert run.max_speed <= SPEED
        assert run.min_distance >= SEPARATION - 1e-3
        if run.delta1_max <= 0.0:
            guaranteed += 1
            assert run.reached_at is not None and run.reached_at <= 1.05 * settle_time
    assert guaranteed >= 10  # the guarantee's premise holds in most runs


def test_fixed_time_bound_is_not_vacuous() -> None:
    """Without the delta1 reward the swarm takes a good part of T_ud, never more."""
    qp = FormationQp(params(settle_time=4.0, slack_weight=0.0))
    x0 = np.array([0.0, 0.0]) + HORIZON
    run = simulate(qp, x0, np.array([1.0, 0.0]), TRIANGLE, 4.2)
    assert run.reached_at is not None
    assert 0.5 < run.reached_at <= 4.2


def cells_box(obstacles: set[tuple[int, int]], a: tuple[int, int],
              b: tuple[int, int], size: float, columns: int, rows: int, radius: float,
              grow: float = 1.0) -> tuple[float, float, float, float]:
    """Box for robot centres over cells a and b, grown by up to `grow` cells into free space
    (the construction the controller uses, `Workspace.grow_box`)."""
    workspace = Workspace(columns, rows, size, frozenset(obstacles))
    box = (min(a[0], b[0]) * size, min(a[1], b[1]) * size,
           (max(a[0], b[0]) + 1) * size, (max(a[1], b[1]) + 1) * size)
    x0, y0, x1, y1 = workspace.grow_box(box, grow * size)
    return (x0 + radius, y0 + radius, x1 - radius, y1 - radius)


def test_grid_moves_reach_and_stay_in_box() -> None:
    """Every formation switch with a stay or a 4-neighbour move of a 1 m grid, from the exact
    centre + offsets (the start of an abstract step), in the move's obstacle-free box."""
    qp = FormationQp(params(settle_time=4.0))
    for source in FORMATIONS:
        for target in FORMATIONS:
            for move in ((0, 0), (1, 0), (0, 1), (-1, 0), (0, -1)):
                to = (2 + move[0], 2 + move[1])
                box = cells_box(set(), (2, 2), to, 1.0, 5, 5, RADIUS, grow=0)
                x0 = np.array([2.5, 2.5]) + source
                run = simulate(qp, x0, np.array([to[0] + 0.5, to[1] + 0.5]), target, 4.2,
                               box=box)
                assert run.failures == 0
                assert run.reached_at is not None and run.reached_at <= 4.0
                xs = np.array(run.states)
                assert np.all(xs[..., 0] >= box[0] - 1e-9) and np.all(xs[..., 0] <= box[2] + 1e-9)
                assert np.all(xs[..., 1] >= box[1] - 1e-9) and np.all(xs[..., 1] <= box[3] + 1e-9)
                assert run.min_distance >= SEPARATION - 1e-3


def test_swaps_stay_safe() -> None:
    """Mirrored formations force robots to pass each other: no collision, no box exit;
    where the QP becomes infeasible (it can with the shared delta1) the robots stop."""
    rng = np.random.default_rng(3)
    qp = FormationQp(params())
    corridor = (0.05, 0.05, 1.95, 0.95)
    cases = [
        (np.array([1.0, 0.5]) + HORIZON, np.array([1.0, 0.5]), -HORIZON, corridor),
        (np.array([0.5, 0.5]) + HORIZON, np.array([1.5, 0.5]), -HORIZON, corridor),
        (np.array([0.0, 0.0]) + VERTICAL, np.array([0.8, 0.3]), -VERTICAL, None),
        (np.array([0.0, 0.0]) + TRIANGLE, np.array([0.0, 0.0]), -TRIANGLE, None),
    ]
    for x0, waypoint, target, box in cases:
        x0 = x0 + rng.normal(0.0, 0.01, x0.shape)
        run = simulate(qp, x0, waypoint, target, 3.0, box=box)
        assert run.min_distance >= SEPARATION - 1e-3
        assert run.max_speed <= SPEED
        if box is not None:
            xs = np.array(run.states)
            assert np.all(xs[..., 0] >= box[0] - 1e-9) and np.all(xs[..., 0] <= box[2] + 1e-9)
            assert np.all(xs[..., 1] >= box[1] - 1e-9) and np.all(xs[..., 1] <= box[3] + 1e-9)
    # a six-robot permutation of a 2 x 3 block
    qp6 = FormationQp(params(robots=6))
    block = np.array([[c * 0.4, r * 0.4] for r in range(2) for c in range(3)])
    block -= block.mean(axis=0)
    run = simulate(qp6, block, np.array([0.5, 0.5]), block[::-1].copy(), 3.0)
    assert run.min_distance >= SEPARATION - 1e-3


def blocked_distance(x: np.ndarray, obstacles: set[tuple[int, int]], columns: int,
                     rows: int) -> float:
    """Smallest distance from a robot centre to a blocked cell or to the outside."""
    best = math.inf
    for px, py in x:
        best = min(best, px, py, columns - px, rows - py)
        for c, r in obstacles:
            dx = max(c - px, 0.0, px - (c + 1))
            dy = max(r - py, 0.0, py - (r + 1))
            best = min(best, math.hypot(dx, dy))
    return best


def test_obstacle_cells_never_entered() -> None:
    """Follow a path of 4-neighbour moves through a corridor of a 5 x 5 grid, using the
    grown free box of each move; no robot disc overlaps a blocked cell or leaves the grid."""
    obstacles = {(1, 1), (2, 1), (3, 1), (1, 3), (2, 3), (3, 3)}

    path = [((0, 2), HORIZON), ((1, 2), HORIZON), ((2, 2), HORIZON), ((3, 2), HORIZON),
            ((4, 2), VERTICAL), ((4, 3), VERTICAL), ((4, 4), TRIANGLE), ((3, 4), HORIZON)]
    qp = FormationQp(params())
    x = np.array([0.5, 2.5]) + VERTICAL
    for (a, _), (b, offsets) in zip(path, path[1:], strict=False):
        box = cells_box(obstacles, a, b, 1.0, 5, 5, RADIUS)
        run = simulate(qp, x, np.array([b[0] + 0.5, b[1] + 0.5]), offsets, 4.0, box=box)
        assert run.failures == 0 and run.reached_at is not None
        for s in run.states:
            assert blocked_distance(s, obstacles, 5, 5) >= RADIUS - 1e-9
        assert run.min_distance >= SEPARATION - 1e-3
        x = run.states[-1]


def test_paper_fig3_scenario() -> None:
    """Fig. 3: from O in vertical formation past a disc obstacle to a waypoint in triangle
    formation within T_ud = 4 s."""
    qp = FormationQp(params(settle_time=4.0, ellipses=1))
    center, rho = np.array([1.2, 1.7]), 0.5
    obstacle = disc_obstacle(tuple(center), rho, RADIUS)
    run = simulate(qp, VERTICAL.copy(), np.array([3.0, 3.0]), TRIANGLE, 4.0,
                   ellipses=[obstacle])
    assert run.failures == 0
    assert run.reached_at is not None and run.reached_at <= 4.0
    gaps = [np.linalg.norm(s - center, axis=1).min() for s in run.states]
    assert min(gaps) >= rho + RADIUS - 1e-3
    assert min(gaps) < rho + RADIUS + 0.05  # the obstacle was in the way
    assert run.min_distance >= SEPARATION - 1e-3


def test_inside_ellipse_and_halfplanes() -> None:
    """The paper's h_O = 1 - (x-eta)^T P (x-eta) keeps robots inside; a half-plane keeps
    them on one side even when the waypoint lies beyond it."""
    qp = FormationQp(params(ellipses=1, halfplanes=1))
    inside = ellipse_region((0.0, 0.0), np.diag([1 / 1.0 ** 2, 1 / 0.6 ** 2]), inside=True)
    wall = (0.0, -1.0, -0.3)  # h = 0.3 - y >= 0
    x = HORIZON.copy()
    for _ in range(200):
        res = qp.solve(x, (0.5, 1.0), HORIZON, None, halfplanes=[wall], ellipses=[inside])
        x = x + DT * res.u
        assert np.all(x[:, 0] ** 2 + x[:, 1] ** 2 / 0.36 <= 1.0 + 1e-3)
        assert np.all(x[:, 1] <= 0.3 + 1e-9)
    assert np.max(x[:, 1]) > 0.25  # pressed against the wall


# -- failures never raise ----------------------------------------------------------------

def _handover_state() -> tuple[np.ndarray, tuple[float, float], tuple[float, float, float, float]]:
    """The 4 x 1 corridor of issue 10 (1 m cells, max_speed 0.6): the swarm "reached" cell
    (1, 0) 0.149 m short of its centre, in exact formation; the next centre is 1.149 m away."""
    return HORIZON + (1.351, 0.5), (2.5, 0.5), (0.05, 0.05, 3.95, 0.95)


def test_shared_slack_contradiction_and_the_split_rows() -> None:
    """Paper rows: the centroid CLF needs delta1 > 0 (the certificate needs more than
    max_speed), the formation rows at their target (h_F < 0, zero gradient) force
    delta1 <= 0: no solution. The split rows relax only the CLFs outside their set."""
    x, waypoint, box = _handover_state()
    paper = FormationQp(params(max_speed=0.6, separation=0.3, clf="paper"))
    res = paper.solve(x, waypoint, HORIZON, box)
    assert res.ok and res.fallback and not res.certified and res.status.startswith("fallback:")
    assert paper.fallbacks == 1 and paper.failures == 0
    split = FormationQp(params(max_speed=0.6, separation=0.3))
    res = split.solve(x, waypoint, HORIZON, box)
    assert res.ok and not res.fallback and res.status == "ok"
    assert not res.certified and res.delta1 > 0.0  # the fixed-time premise fails here ...
    assert np.all(res.u[:, 0] > 0.55)  # ... and the swarm still moves at full speed
    # from the nominal start (1 m away) the certificate holds
    res = split.solve(x + (0.149, 0.0), waypoint, HORIZON, box)
    assert res.ok and res.certified and res.delta1 <= 0.0


def test_both_formulations_reach_from_the_handover() -> None:
    x, waypoint, box = _handover_state()
    for clf in ("split", "paper"):
        qp = FormationQp(params(max_speed=0.6, separation=0.3, clf=clf))
        run = simulate(qp, x, np.array(waypoint), HORIZON, 4.0, box=box)
        assert run.reached_at is not None and run.failures == 0, clf


@pytest.mark.parametrize("clf", ["split", "paper"])
def test_fallback_keeps_safety(clf: str) -> None:
    """All robots on the box's right wall, the target beyond it: whatever answers (the QP or
    its fallback), no robot moves through the wall and the speed limit holds."""
    qp = FormationQp(params(clf=clf))
    box = (0.0, 0.0, 1.0, 1.0)
    x = np.array([[1.0, 0.2], [1.0, 0.5], [1.0, 0.8]])
    offsets = VERTICAL * (0.3 / 0.35)  # the formation is exact
    res = qp.solve(x, (3.0, 0.5), offsets, box)
    assert res.ok and qp.failures == 0
    assert res.fallback == (clf == "paper") and not res.certified
    assert np.all(res.u[:, 0] <= 1e-6)
    assert np.all(np.hypot(res.u[:, 0], res.u[:, 1]) <= SPEED)
    fallback = qp.fallback()  # the fallback alone: it moves along the wall, towards the target
    assert qp._attempt(fallback) is None
    u = fallback.out[:6].reshape(3, 2)
    assert np.all(u[:, 0] <= 1e-6)
    ok = qp.solve(x, (0.5, 0.5), offsets, box)  # and a reachable target works as before
    assert ok.ok and not ok.fallback


def test_a_stop_only_where_no_safe_command_is_computed() -> None:
    """Barrier rows forbid only getting worse, so u = 0 is always safe and the QP keeps
    answering even from a state that violates every barrier; it stops (u = 0, counted in
    `failures`) only on inputs it cannot solve at all."""
    qp = FormationQp(params())
    x = np.array([[2.0, 0.5], [2.05, 0.5], [2.1, 0.5]])  # too close and outside the box
    res = qp.solve(x, (0.5, 0.5), HORIZON, (0.0, 0.0, 1.0, 1.0))
    assert res.ok and qp.failures == 0
    d = pair_distances(x + DT * res.u)
    assert np.all(d >= pair_distances(x) - 1e-9)  # no pair gets closer
    assert np.all((x + DT * res.u)[:, 0] <= x[:, 0] + 1e-9)  # none gets farther out
    stop = qp.solve(np.full((3, 2), np.nan), (0.5, 0.5), HORIZON)
    assert not stop.ok and np.all(stop.u == 0.0) and math.isnan(stop.delta1)
    assert qp.failures == 1


def test_waypoint_inside_obstacle_is_handled() -> None:
    qp = FormationQp(params(ellipses=1))
    center = np.array([1.5, 0.0])
    obstacle = disc_obstacle(tuple(center), 0.4, RADIUS)
    run = simulate(qp, HORIZON.copy(), center, HORIZON, 2.0, ellipses=[obstacle])
    assert run.reached_at is None
    for s in run.states:
        assert np.linalg.norm(s - center, axis=1).min() >= 0.45 - 1e-3


@pytest.mark.parametrize("bad", ["nan", "shape", "slots", "waypoint"])
def test_bad_input_is_a_status(bad: str) -> None:
    qp = FormationQp(params(ellipses=1))
    w: tuple[float, ...]
    x, w, f = HORIZON.copy(), (1.0, 0.0), HORIZON
    kw: SolveOptions = {}
    if bad == "nan":
        x[0, 0] = math.nan
    elif bad == "shape":
        x = np.zeros((4, 2))
    elif bad == "slots":
        kw["ellipses"] = [disc_obstacle((5, 5), 0.1), disc_obstacle((6, 6), 0.1)]
    else:
        w = (1.0,)
    res = qp.solve(x, w, f, **kw)
    assert not res.ok and np.all(res.u == 0.0) and res.u.shape == (3, 2)
    assert qp.solve(HORIZON, (1.0, 0.0), HORIZON).ok


# -- solvers, options, helpers ----------------------------------------------------------

@pytest.mark.parametrize("solver", QP_SOLVERS)
def test_every_solver(solver: str) -> None:
    reference = FormationQp(params(solver="daqp", ellipses=1))
    qp = FormationQp(params(solver=solver, ellipses=1))
    x = np.array([[0.0, -0.35], [0.05, 0.0], [0.0, 0.35]])
    args = (x, (1.0, 0.6), TRIANGLE, (-1.0, -1.0, 2.0, 2.0))
    obstacle = [disc_obstacle((0.5, 0.1), 0.2, RADIUS)]
    a = reference.solve(*args, ellipses=obstacle)
    b = qp.solve(*args, ellipses=obstacle)
    assert a.ok and b.ok, (a.status, b.status)
    assert np.max(np.abs(a.u - b.u)) <= 1e-3 * SPEED
    run = simulate(qp, x, np.array([1.0, 0.6]), TRIANGLE, 2.0, ellipses=obstacle)
    assert run.failures == 0 and run.reached_at is not None


def test_local_pairs() -> None:
    """pairs="local": star formation CLF with d_F / 2 (so every pair ends within d_F) and
    collision CBFs only for close pairs."""
    assert formation_pairs(4, "local") == [(0, 1), (0, 2), (0, 3)]
    assert len(formation_pairs(4)) == 6
    r = 9
    grid = np.array([[c, rr] for rr in range(3) for c in range(3)], dtype=float)
    start = (grid - grid.mean(axis=0)) * 0.4
    target = (grid - grid.mean(axis=0)) * np.array([0.55, 0.3])
    qp = FormationQp(params(robots=r, pairs="local"))
    run = simulate(qp, start, np.array([1.0, 0.5]), target, 4.0)
    assert run.failures == 0
    assert run.reached_at is not None  # reached() checks all pairs against d_F
    assert run.min_distance >= SEPARATION - 1e-3
    # too few slots for the close pairs: a status, not a crash
    tight = FormationQp(params(robots=r, pairs="local", local_pairs=2, local_radius=1.0))
    res = tight.solve(start, (1.0, 0.5), target)
    assert not res.ok and "local pairs" in res.status


def test_reached() -> None:
    x = np.array([1.0, 1.0]) + HORIZON
    assert reached(x, (1.0, 1.0), HORIZON, 0.15, 0.05)
    assert not reached(x, (1.2, 1.0), HORIZON, 0.15, 0.05)
    assert not reached(x, (1.0, 1.0), VERTICAL, 0.15, 0.05)
    y = x.copy()
    y[0, 0] += 0.04  # pair (0, 1) off by 0.04, centroid off by 0.013
    assert reached(y, (1.0, 1.0), HORIZON, 0.15, 0.05)
    y[0, 0] += 0.02
    assert not reached(y, (1.0, 1.0), HORIZON, 0.15, 0.05)


def test_grown_box() -> None:
    obstacles = {(1, 1), (3, 3)}

    # corridor cell: neighbours above/below blocked on part of the strip -> no growth there
    assert cells_box(obstacles, (1, 2), (2, 2), 1.0, 5, 5, 0.0, grow=0) == (1.0, 2.0, 3.0, 3.0)
    box = cells_box(obstacles, (1, 2), (2, 2), 1.0, 5, 5, 0.05)
    assert box == pytest.approx((0.05, 2.05, 3.95, 2.95))  # grows left and right only
    # open corner: grows into the free strips, stays inside the workspace
    assert cells_box(obstacles, (0, 4), (0, 4), 1.0, 5, 5, 0.05) == pytest.approx(
        (0.05, 3.05, 1.95, 4.95))
    assert cells_box(obstacles, (4, 0), (4, 0), 2.0, 5, 5, 0.1, grow=2) == pytest.approx(
        (4.1, 0.1, 9.9, 5.9))
    assert box_halfplanes((0, 1, 2, 3)) == [(1.0, 0.0, 0), (0.0, 1.0, 1), (-1.0, 0.0, -2),
                                            (0.0, -1.0, -3)]


def test_params_are_validated() -> None:
    for bad in (dict(mu=1.0), dict(solver="nope"), dict(pairs="some"), dict(polygon_sides=2),
                dict(max_speed=0.0), dict(robots=0)):
        with pytest.raises(ValueError):
            FormationQp(params(**bad))
    p = params(settle_time=4.0, mu=1.5)
    assert p.clf_gain == pytest.approx(1.5 * math.pi / 8)
    assert p.clf_exponents == pytest.approx((1 + 1 / 1.5, 1 - 1 / 1.5))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=6, max_size=6),
       st.tuples(st.floats(-3, 3), st.floats(-3, 3)),
       st.sampled_from(range(3)))
def test_never_raises_and_speed_limit(coords: list[float], waypoint: tuple[float, float],
                                      which: int) -> None:
    qp = _SHARED_QP
    res = qp.solve(np.array(coords).reshape(3, 2), waypoint, FORMATIONS[which],
                   (-2.0, -2.0, 2.0, 2.0))
    assert res.u.shape == (3, 2)
    assert np.all(np.hypot(res.u[:, 0], res.u[:, 1]) <= SPEED)
    assert res.ok or np.all(res.u == 0.0)


_SHARED_QP = FormationQp(params())


# -- self-containment --------------------------------------------------------------------

@pytest.mark.parametrize("name", ["params.py", "rows.py", "qp.py", "program.py", "runtime.py"])
def test_controller_files_are_self_contained(name: str) -> None:
    """What the generated module embeds imports only the standard library, numpy, casadi,
    scipy (the robot-to-slot assignment) and (the files pasted before it) the controller
    package itself."""
    text = (QP_FILE.parent / name).read_text("utf-8")
    tree = ast.parse(text)
    allowed = {"casadi", "numpy", "scipy", "contextlib", "math", "os", "sys", "collections",
               "dataclasses", "typing", "functools", "itertools", "enum",
               "importlib"}
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            assert all(a.name.split(".")[0] in allowed for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            assert node.level == 0
            assert module.split(".")[0] in allowed or module.startswith("swarmspec.controller.")
            assert module != "__future__"
    for node in tree.body[1:]:  # after the docstring: imports, defs, constants, docstrings
        assert isinstance(node, (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.ClassDef,
                                 ast.Assign, ast.AnnAssign, ast.Expr)), ast.dump(node)[:80]
        if isinstance(node, ast.Expr):
            assert isinstance(node.value, ast.Constant) and isinstance(node.value.value, str)
    if name != "qp.py":
        return
    # embedded mid-module, after other code, the text still works
    imports = [n for n in tree.body if isinstance(n, (ast.Import, ast.ImportFrom))]
    last = max(n.end_lineno or n.lineno for n in imports)
    body = "\n".join(text.split("\n")[last:])
    header = "\n".join(ast.get_source_segment(text, n) or "" for n in imports)
    namespace: dict[str, Any] = {"__name__": "embedded_controller"}  # exec's globals type
    exec(compile(header + "\nX = 1\n" + body, "embedded", "exec"), namespace)  # noqa: S102
    embedded = namespace["FormationQp"](namespace["QpParams"](robots=3, max_speed=5.0,
                                                              separation=0.2))
    assert embedded.solve(HORIZON, (1.0, 0.0), HORIZON).ok


def test_the_language_offers_exactly_the_qp_solvers() -> None:
    from swarmspec.controller.params import DEFAULT_QP_SOLVER, QP_SOLVERS
    from swarmspec.frontend.resolve import CONTROL_PARAMS

    assert set(CONTROL_PARAMS["solver"].choices) == set(QP_SOLVERS)
    assert QpParams(robots=1).solver == DEFAULT_QP_SOLVER


# -- the per-robot decomposition (large swarms) -------------------------------------------

def block_offsets(side: int, spacing: float) -> np.ndarray:
    """A side x side block of robots `spacing` apart, centred on 0."""
    cells = np.array([[c, r] for r in range(side) for c in range(side)], dtype=float)
    offsets: np.ndarray = (cells - cells.mean(axis=0)) * spacing
    return offsets


def test_large_swarms_solve_per_robot_and_the_paper_case_centrally() -> None:
    assert not params().per_robot and not FormationQp(params()).per_robot
    assert params(robots=PER_ROBOT_FROM).per_robot
    assert not params(robots=PER_ROBOT_FROM, decomposition="central").per_robot
    assert params(robots=3, decomposition="per_robot").per_robot


@pytest.mark.parametrize("turn", [False, True], ids=["one cell", "one cell, turned"])
def test_per_robot_block_moves_one_cell_safely(turn: bool) -> None:
    """25 robots in a 5 x 5 block (0.5 m apart) move one 1 m cell with the per-robot QPs
    (the default at this size); turned, every robot crosses the block to the opposite slot.
    No pair comes closer than the separation and no solve stops."""
    start = block_offsets(5, 0.5)
    target = start[::-1] if turn else start
    qp = FormationQp(params(robots=25))
    assert qp.per_robot
    run = simulate(qp, start, np.array([1.0, 0.0]), target, 6.0, stop=not turn)
    assert run.failures == 0, run.statuses[:3]
    assert run.min_distance >= SEPARATION - 1e-6
    assert run.max_speed <= SPEED * (1 + 1e-9)
    if not turn:
        assert run.reached_at is not None and run.reached_at < 3.0


def test_per_robot_neighbour_slots_exhausted_is_a_status() -> None:
    start = block_offsets(3, 0.35)
    qp = FormationQp(params(robots=9, decomposition="per_robot", neighbours=2))
    res = qp.solve(start, (1.0, 0.0), start)
    assert not res.ok and "neighbour slots" in res.status and np.all(res.u == 0.0)
