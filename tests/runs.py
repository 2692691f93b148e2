"""Hand-made `Run` records for the monitor and plot tests (no synthesis, no QP).

`build_run` turns a list of abstract steps (cell, formation, inputs) into a
run: the centroid moves in a straight line from cell centre to cell centre,
the formation morphs collision-free (a rotation when the target formation is
the start one turned by +-90 degrees, a staged choreography for the paper's
horizon -> triangle and back, plain interpolation otherwise), each step takes
`step_time` seconds, sampled every `dt`. Velocities are forward differences.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from swarmspec.formula import Value
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission
from swarmspec.record import Letter, Run
from swarmspec.simulation.simulate import propositions

ROOT = Path(__file__).resolve().parent.parent
PAPER = ROOT / "specs" / "contract_example.swarm"  # the map these hand-made runs follow

Step = tuple[tuple[int, int], str, dict[str, Value]]

ON: dict[str, Value] = {"battery": True}
OFF: dict[str, Value] = {"battery": False}

GOOD_STEPS: list[Step] = [
    ((0, 0), "vertical", ON),      # 0: start at home
    ((0, 0), "horizon", ON),       # 1: turn for the corridor
    ((1, 0), "horizon", ON),
    ((2, 0), "horizon", ON),
    ((3, 0), "horizon", ON),
    ((4, 0), "horizon", ON),       # 5
    ((4, 0), "vertical", ON),      # 6: turn for the vertical passage
    ((4, 1), "vertical", ON),
    ((4, 2), "vertical", ON),
    ((4, 3), "vertical", ON),
    ((3, 3), "vertical", ON),      # 10: goal
    ((3, 3), "horizon", ON),
    ((3, 3), "triangle", ON),      # 12: goal & triangle
]


def paper_mission() -> Mission:
    result = load(PAPER)
    assert result.mission is not None
    return result.mission


def paper_mission_with(extra: str) -> Mission:
    """The paper case plus extra statements (e.g. another guarantee)."""
    result = load_text(PAPER.read_text(encoding="utf-8") + "\n" + extra + "\n",
                       str(PAPER))
    assert result.mission is not None, result.diagnostics
    return result.mission


def _rotation(a: np.ndarray, b: np.ndarray) -> float | None:
    for angle in (math.pi / 2, -math.pi / 2, math.pi):
        c, s = math.cos(angle), math.sin(angle)
        if np.allclose(a @ np.array([[c, s], [-s, c]]), b, atol=1e-9):
            return angle
    return None


def _polyline(points: Sequence[Sequence[float]], s: float) -> np.ndarray:
    """Point at fraction s in [0, 1] along a polyline, parametrised by equal segments."""
    n = len(points) - 1
    k = min(int(s * n), n - 1)
    u = s * n - k
    point: np.ndarray = (1 - u) * np.asarray(points[k]) + u * np.asarray(points[k + 1])
    return point


_H = [(-0.35, 0.0), (0.0, 0.0), (0.35, 0.0)]
_T = [(0.0, 0.3), (-0.26, -0.15), (0.26, -0.15)]
# horizon -> triangle in three stages: robot 0 over the top, then robot 1, then 2 (and 0 in).
_STAGED = [
    [[_H[0], (-0.35, 0.35), (0.0, 0.35)], [(0.0, 0.35)], [(0.0, 0.35), _T[0]]],
    [[_H[1]], [_H[1], _T[1]], [_T[1]]],
    [[_H[2]], [_H[2]], [_H[2], _T[2]]],
]


def _staged(s: float, reverse: bool) -> np.ndarray:
    if reverse:
        s = 1.0 - s
    stage = min(int(s * 3), 2)
    u = s * 3 - stage
    out = []
    for robot in _STAGED:
        pts = robot[stage]
        out.append(np.asarray(pts[0]) if len(pts) == 1 else _polyline(pts, u))
    return np.asarray(out)


def morph(a: np.ndarray, b: np.ndarray) -> Callable[[float], np.ndarray]:
    """Offsets at fraction s of the change from formation a to formation b."""
    if np.allclose(a, b):
        return lambda s: a
    angle = _rotation(a, b)
    if angle is not None:
        def rotate(s: float) -> np.ndarray:
            c, sn = math.cos(angle * s), math.sin(angle * s)
            turned: np.ndarray = a @ np.array([[c, sn], [-sn, c]])
            return turned
        return rotate
    if np.allclose(a, _H) and np.allclose(b, _T):
        return lambda s: _staged(s, False)
    if np.allclose(a, _T) and np.allclose(b, _H):
        return lambda s: _staged(s, True)
    return lambda s: (1 - s) * a + s * b


def build_run(mission: Mission, steps: Sequence[Step], *, step_time: float = 2.0,
              step_times: dict[int, float] | None = None, dt: float = 0.05,
              hold: float = 0.5, unreached_last: bool = False,
              assumption_bad: Sequence[int] = ()) -> Run:
    """A run through `steps` (letter 0 is the start, reached at t = 0).

    step_times overrides the duration of single letters; `unreached_last`
    cuts the run half way into the last step (its time_reached is None);
    `assumption_bad` lists letters flagged with assumption_ok=False."""
    step_times = step_times or {}
    grid = mission.grid
    offsets = {f.name: np.asarray(f.offsets, dtype=float) for f in mission.formations}
    names = mission.formation_names
    domains = [i.domain for i in mission.inputs]
    valuations = tuple(itertools.product(*domains))
    input_names = tuple(i.name for i in mission.inputs)

    (cell0, form0, inputs0) = steps[0]
    centre = np.asarray(grid.center(cell0))
    times = [0.0]
    pos = [centre + offsets[form0]]
    tcell = [cell0]
    tform = [names.index(form0)]
    tval = [valuations.index(tuple(inputs0[n] for n in input_names))]
    word = [Letter(0, dict(inputs0), cell0, form0, 0.0, 0.0, propositions(mission, cell0, form0,
                                                                     inputs0),
                   0 not in assumption_bad)]
    t = 0.0
    for k in range(1, len(steps)):
        cell, form, inputs = steps[k]
        prev_cell, prev_form, _ = steps[k - 1]
        duration = step_times.get(k, step_time)
        a, b = np.asarray(grid.center(prev_cell)), np.asarray(grid.center(cell))
        change = morph(offsets[prev_form], offsets[form])
        n = max(1, round(duration / dt))
        last = unreached_last and k == len(steps) - 1
        samples = range(1, n // 2 + 1) if last else range(1, n + 1)
        # motion over the first 90 % of the step, then a short rest at the target
        for j in samples:
            s = min(1.0, j / (0.9 * n))
            times.append(t + j * dt)
            pos.append((1 - s) * a + s * b + change(s))
            tcell.append(cell)
            tform.append(names.index(form))
            tval.append(valuations.index(tuple(inputs[nm] for nm in input_names)))
        reached = None if last else t + n * dt
        word.append(Letter(k, dict(inputs), cell, form, t, reached,
                           propositions(mission, cell, form, inputs), k not in assumption_bad))
        t += n * dt
    if not unreached_last:
        for j in range(1, round(hold / dt) + 1):
            times.append(t + j * dt)
            pos.append(pos[-1])
            tcell.append(tcell[-1])
            tform.append(tform[-1])
            tval.append(tval[-1])
    positions = np.asarray(pos)
    velocities = np.zeros_like(positions)
    velocities[:-1] = np.diff(positions, axis=0) / dt
    return Run(mission_file=str(PAPER), source_sha256=mission.source_sha256, dt=dt,
               formation_names=names, input_names=input_names, valuations=valuations,
               times=np.asarray(times), positions=positions, velocities=velocities,
               target_cells=np.asarray(tcell, dtype=int),
               target_formations=np.asarray(tform, dtype=int),
               valuation_index=np.asarray(tval, dtype=int), word=tuple(word),
               qp_solves=len(times), qp_failures=0,
               assumption_violations=len(assumption_bad))


RETURN_STEPS: list[Step] = [
    ((3, 3), "horizon", OFF),      # 13: battery low: head home
    ((3, 3), "vertical", OFF),
    ((4, 3), "vertical", OFF),     # 15
    ((4, 2), "vertical", OFF),
    ((4, 1), "vertical", OFF),
    ((4, 0), "vertical", OFF),
    ((4, 0), "horizon", OFF),
    ((3, 0), "horizon", OFF),      # 20
    ((2, 0), "horizon", OFF),
    ((1, 0), "horizon", OFF),
    ((0, 0), "horizon", OFF),      # 23: home, charging
    ((0, 0), "vertical", ON),      # 24: charged again
    ((0, 0), "horizon", ON),
    ((1, 0), "horizon", ON),
]


def good_run(mission: Mission | None = None) -> Run:
    return build_run(mission or paper_mission(), GOOD_STEPS)


def long_run(mission: Mission | None = None) -> Run:
    """Out to the goal, home on low battery, and off again (an input change)."""
    return build_run(mission or paper_mission(), GOOD_STEPS + RETURN_STEPS)


def edit_positions(run: Run, fn: Callable[[np.ndarray, np.ndarray], None]) -> Run:
    """A copy of `run` with fn(times, positions) applied in place to a copy of positions."""
    p = run.positions.copy()
    fn(run.times, p)
    return replace(run, positions=p)
