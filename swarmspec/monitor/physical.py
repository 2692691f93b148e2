"""Checks on the physical run, the sampled trajectory.

Never excused: the QP's runtime guarantees do not depend on the inputs.
  * separation: every pair's centre distance >= separation - 1e-3 m;
  * obstacles: every robot's disc (its radius) does not overlap an obstacle
    cell, exact disc-versus-square geometry, 1e-3 m tolerance;
  * boundary: every disc inside the workspace, 1e-3 m tolerance;
  * speed: every command |u_i| <= max_speed + 1e-9 on every sample, whatever the plant;
  * motion: the recorded positions between samples, and the robots' recorded actual
    velocities, no faster than the plant's declared envelope: max_speed x (1 + its
    speed_overshoot; 0 for the ideal and lag plants; record.PlantInfo);
  * settle: time_reached - time_chosen <= 1.05 settle_time for every letter;
    a target still unreached when the run ended is fine only if the run ended
    within 1.05 settle_time of choosing it;
  * arrival: at time_reached the swarm really is there, judged by the positions and not by
    the controller's tolerances: the centroid is in the letter's cell, and the robots are in
    the letter's formation up to the letter's robot-to-slot assignment (every pair within
    formation_tolerance + 1e-3 m of it), at the nearest sample or a neighbour. The claimed
    formation is judged by the tolerance alone: another formation of the mission closer to
    the robots does not fail the arrival (two formations nearer each other than the
    tolerance cannot be told apart by it; lint warns W409), it is only named when the
    arrival fails;
  * qp: QP stops (u = 0) are a warning;
  * certificate: the share of each move's control steps under the fixed-time certificate
    (information: the settle check judges the timing itself).

A violation lasting several samples is one finding per episode, at its worst
sample. Every check returns the statistics it measured (for the report).
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from scipy.optimize import linear_sum_assignment

from swarmspec.mission import Grid, Mission
from swarmspec.monitor.report import FAILURE, WARNING, Findings
from swarmspec.record import HELD, Letter, Run

GEOMETRY_TOLERANCE = 1e-3
"""Metres allowed below separation, into an obstacle or across the boundary."""
SPEED_TOLERANCE = 1e-9
SETTLE_ALLOWANCE = 0.05
"""Relative slack on settle_time."""

Stats = dict[str, float]


def _episodes(bad: np.ndarray, worst: np.ndarray, *, lowest: bool
              ) -> list[tuple[int, int, int]]:
    """Contiguous runs [a, b) of True samples, each with its worst sample k (the lowest or
    highest `worst`)."""
    if not np.any(bad):
        return []
    padded = np.concatenate(([False], bad, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    pick = np.argmin if lowest else np.argmax
    return [(a, b, a + int(pick(worst[a:b])))
            for a, b in zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True)]


def _chunks(samples: int, per_sample: int) -> Iterator[slice]:
    """Sample ranges small enough that per_sample numbers each fit in memory."""
    size = max(1, 2_000_000 // max(1, per_sample))
    for a in range(0, samples, size):
        yield slice(a, a + size)


def check_separation(mission: Mission, run: Run, found: Findings) -> Stats:
    x, t = run.positions, run.times
    r = x.shape[1]
    sep = mission.params.separation
    if r < 2:
        found.row("separation", "one robot")
        return {}
    iu, ju = np.triu_indices(r, 1)
    dmin = np.empty(len(t))
    pair = np.empty(len(t), dtype=int)
    for sl in _chunks(len(t), len(iu)):
        d = np.linalg.norm(x[sl][:, iu] - x[sl][:, ju], axis=2)
        pair[sl] = np.argmin(d, axis=1)
        dmin[sl] = d[np.arange(d.shape[0]), pair[sl]]
    bad = dmin < sep - GEOMETRY_TOLERANCE
    for a, b, k in _episodes(bad, dmin, lowest=True):
        i, j = int(iu[pair[k]]), int(ju[pair[k]])
        found.add("separation", FAILURE, f"robots {i} and {j} are {dmin[k]:.3f} m apart "
                                         f"(separation {sep} m) during t = {t[a]:.2f}.."
                                         f"{t[b - 1]:.2f} s", t[k])
    k = int(np.argmin(dmin))
    found.row("separation", f"min distance {dmin[k]:.3f} m (robots {iu[pair[k]]},"
                            f"{ju[pair[k]]} at t = {t[k]:.2f} s), required {sep} m")
    return {"min_separation": float(dmin[k])}


def _obstacle_clearance(grid: Grid, radius: float, x: np.ndarray
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Per sample and robot: the distance from its centre to the nearest obstacle cell its
    disc could touch (inf if none) and that cell's (column, row)."""
    s = grid.cell_size
    blocked = np.zeros((grid.columns + 2, grid.rows + 2), dtype=bool)
    for col, row in grid.obstacles:
        blocked[col + 1, row + 1] = True
    reach = max(1, int(math.ceil(radius / s)))
    base = np.floor(x / s).astype(int)
    clearance = np.full(x.shape[:2], np.inf)
    where = np.full(x.shape[:2] + (2,), -1, dtype=int)
    # only the cells around each robot's own: a disc reaches at most `reach` cells away
    for dc in range(-reach, reach + 1):
        for dr in range(-reach, reach + 1):
            c = base[..., 0] + dc
            r = base[..., 1] + dr
            inside = (c >= 0) & (c < grid.columns) & (r >= 0) & (r < grid.rows)
            hit = np.zeros_like(inside)
            hit[inside] = blocked[c[inside] + 1, r[inside] + 1]
            if not np.any(hit):
                continue
            gx = np.maximum(np.maximum(c * s - x[..., 0], 0.0), x[..., 0] - (c + 1) * s)
            gy = np.maximum(np.maximum(r * s - x[..., 1], 0.0), x[..., 1] - (r + 1) * s)
            d = np.where(hit, np.hypot(gx, gy), np.inf)
            closer = d < clearance
            clearance[closer] = d[closer]
            where[closer] = np.stack([c, r], axis=-1)[closer]
    return clearance, where


def check_obstacles(mission: Mission, run: Run, found: Findings) -> Stats:
    grid, radius = mission.grid, mission.params.radius
    x, t = run.positions, run.times
    if not grid.obstacles:
        found.row("obstacles", "no obstacle cells")
        return {}
    clearance, where = _obstacle_clearance(grid, radius, x)
    gap = clearance - radius  # <0: the disc overlaps an obstacle cell
    worst = gap.min(axis=1)
    bad = worst < -GEOMETRY_TOLERANCE
    for a, b, k in _episodes(bad, worst, lowest=True):
        i = int(np.argmin(gap[k]))
        cell = tuple(int(v) for v in where[k, i])
        found.add("obstacles", FAILURE, f"robot {i} overlaps obstacle cell {cell} by "
                                        f"{-gap[k, i]:.3f} m during t = {t[a]:.2f}.."
                                        f"{t[b - 1]:.2f} s", t[k])
    k = int(np.argmin(worst))
    finite = math.isfinite(float(worst[k]))
    found.row("obstacles", f"min clearance {worst[k]:.3f} m (t = {t[k]:.2f} s)" if finite
              else "no robot ever near an obstacle cell")
    return {"min_obstacle_clearance": float(worst[k]) if finite else math.inf}


def check_boundary(mission: Mission, run: Run, found: Findings) -> Stats:
    grid, radius = mission.grid, mission.params.radius
    x, t = run.positions, run.times
    margin = np.minimum.reduce([x[..., 0], grid.width - x[..., 0],
                                x[..., 1], grid.height - x[..., 1]]) - radius
    worst = margin.min(axis=1)
    bad = worst < -GEOMETRY_TOLERANCE
    for a, b, k in _episodes(bad, worst, lowest=True):
        i = int(np.argmin(margin[k]))
        px, py = x[k, i]
        found.add("boundary", FAILURE, f"robot {i} at ({px:.3f}, {py:.3f}) leaves the "
                                       f"{grid.width:g} x {grid.height:g} m workspace by "
                                       f"{-margin[k, i]:.3f} m during t = {t[a]:.2f}.."
                                       f"{t[b - 1]:.2f} s", t[k])
    k = int(np.argmin(worst))
    found.row("boundary", f"min clearance {worst[k]:.3f} m (t = {t[k]:.2f} s)")
    return {"min_boundary_clearance": float(worst[k])}


def check_speed(mission: Mission, run: Run, found: Findings) -> Stats:
    """The commanded velocities never exceed max_speed."""
    t = run.times
    limit = mission.params.max_speed
    worst = _overspeed(found, "speed", run.velocities, t, limit, "moves at",
                       f"max_speed {limit} m/s")
    k = int(np.argmax(worst))
    found.row("speed", f"max {worst[k]:.3f} m/s (t = {t[k]:.2f} s), limit {limit} m/s")
    return {"max_speed": float(worst[k])}


def _envelope(mission: Mission, run: Run) -> tuple[float, str]:
    """The actual speed the run's plant may reach (m/s), and how to say it."""
    limit = mission.params.max_speed
    overshoot = run.plant.speed_overshoot
    if not overshoot:
        return limit, f"max_speed {limit} m/s"
    return limit * (1.0 + overshoot), (f"the {run.plant.name} plant's envelope "
                                       f"{limit * (1.0 + overshoot):.3f} m/s = max_speed "
                                       f"{limit} m/s + {overshoot:.0%}")


def check_motion(mission: Mission, run: Run, found: Findings) -> Stats:
    """The recorded positions and actual velocities never move faster than the plant's
    envelope: max_speed, plus the overshoot the plant declares (the commands themselves are
    held to max_speed by `check_speed`)."""
    x, t = run.positions, run.times
    limit, envelope = _envelope(mission, run)
    if len(t) < 2:
        found.row("motion", "one sample")
        return {}
    dt = np.diff(t)
    speed = np.linalg.norm(np.diff(x, axis=0), axis=2) / dt[:, None]
    worst = speed.max(axis=1)
    bad = worst > limit * (1 + 1e-6) + 1e-6
    for _, _, k in _episodes(bad, worst, lowest=False):
        i = int(np.argmax(speed[k]))
        found.add("motion", FAILURE, f"robot {i} moves {worst[k] * dt[k]:.3f} m in "
                                     f"{dt[k]:.3f} s ({worst[k]:.2f} m/s, {envelope}) "
                                     f"between t = {t[k]:.2f} and {t[k + 1]:.2f} s", t[k])
    k = int(np.argmax(worst))
    stats = {"max_position_speed": float(worst[k])}
    row = f"positions move at most {worst[k]:.3f} m/s between samples"
    actual = _check_actual(run, limit, envelope, found)
    if actual is not None:
        stats["max_actual_speed"] = actual
        row += f", actual speed at most {actual:.3f} m/s"
    found.row("motion", f"{row}; limit {envelope}")
    return stats


def _check_actual(run: Run, limit: float, envelope: str, found: Findings) -> float | None:
    """The robots' recorded actual velocities within the envelope; the highest speed (None:
    a record without them, or with malformed ones)."""
    v, t = run.actual_velocities, run.times
    if v is None:
        return None
    if v.shape != run.positions.shape or not np.all(np.isfinite(v)):
        found.add("motion", FAILURE, f"the actual velocities have shape {v.shape} (positions "
                                     f"{run.positions.shape}) or non-finite numbers", 0.0)
        return None
    return float(_overspeed(found, "motion", v, t, limit, "flies at", envelope).max())


def _overspeed(found: Findings, check: str, velocities: np.ndarray, t: np.ndarray,
               limit: float, verb: str, limit_text: str) -> np.ndarray:
    """Per sample, the fastest robot's speed; every episode above `limit` is a failure of
    `check`, naming the robot ("robot 2 <verb> 5.1 m/s (<limit_text>) during ...")."""
    speed = np.linalg.norm(velocities, axis=2)
    worst: np.ndarray = speed.max(axis=1)
    for a, b, k in _episodes(worst > limit + SPEED_TOLERANCE, worst, lowest=False):
        i = int(np.argmax(speed[k]))
        found.add(check, FAILURE, f"robot {i} {verb} {worst[k]:.3f} m/s ({limit_text}) "
                                  f"during t = {t[a]:.2f}..{t[b - 1]:.2f} s", t[k])
    return worst


def check_settle(mission: Mission, run: Run, found: Findings) -> Stats:
    settle_time = mission.params.settle_time
    limit = settle_time * (1.0 + SETTLE_ALLOWANCE)
    longest = 0.0
    for x in run.word:
        if x.time_reached is not None:
            took = x.time_reached - x.time_chosen
            longest = max(longest, took)
            if took > limit:
                found.add("settle", FAILURE, f"letter {x.step} ({x.cell} {x.formation}) took "
                                             f"{took:.2f} s to reach (settle_time "
                                             f"{settle_time} s)", x.time_chosen, x.step)
        else:
            waited = run.duration - x.time_chosen
            longest = max(longest, waited)
            if waited >= limit:
                found.add("settle", FAILURE, f"letter {x.step} ({x.cell} {x.formation}) was "
                                             f"never reached in the {waited:.2f} s left "
                                             f"(settle_time {settle_time} s)",
                          x.time_chosen, x.step)
    found.row("settle", f"longest step {longest:.2f} s, limit {settle_time} s + "
                        f"{SETTLE_ALLOWANCE:.0%}")
    return {"longest_step": longest}


def formation_error(positions: np.ndarray, offsets: np.ndarray,
                    assignment: tuple[int, ...] | None = None) -> float:
    """max over pairs |x_ij - f_ij| with robot i in slot assignment[i] of the formation: how far
    the robots are from its shape. Without an assignment, the one with the least total squared
    distance between centroid-relative positions and slots (the shape, whoever is where)."""
    if assignment is None:
        rel = positions - positions.mean(axis=0)
        cost = ((rel[:, None, :] - (offsets - offsets.mean(axis=0))[None, :, :]) ** 2).sum(2)
        robots, slots = linear_sum_assignment(cost)
        assignment = tuple(int(k) for k in slots[np.argsort(robots)])
    e = positions - offsets[list(assignment)]
    return float(np.max(np.linalg.norm(e[:, None] - e[None, :], axis=2)))


@dataclass(frozen=True)
class _Arrival:
    """Where the swarm is at one sample, against a letter's claim."""

    in_cell: bool
    margin: float
    """Distance from the centroid to the nearest edge of the letter's cell (< 0: outside)."""
    error: float
    """Formation error to the letter's formation."""
    nearest: str
    """The mission's formation with the smallest error (the letter's on ties): named in a
    failure's message, never a reason for one."""

    def ok(self, tolerance: float) -> bool:
        return self.in_cell and self.error <= tolerance + GEOMETRY_TOLERANCE


def _arrival(grid: Grid, offsets: dict[str, np.ndarray], letter: Letter,
             positions: np.ndarray) -> _Arrival:
    c = positions.mean(axis=0)
    s = grid.cell_size
    col, row = letter.cell
    margin = float(min(c[0] - col * s, (col + 1) * s - c[0], c[1] - row * s,
                       (row + 1) * s - c[1]))
    errors = {name: formation_error(positions, f,
                                    letter.assignment if name == letter.formation else None)
              for name, f in offsets.items()}
    error = errors[letter.formation]
    nearest = min(errors, key=lambda n: (errors[n], n != letter.formation))
    return _Arrival(grid.cell_of(c) == letter.cell and margin >= 0.0, margin, error, nearest)


def check_arrival(mission: Mission, run: Run, found: Findings) -> Stats:
    grid, tolerance = mission.grid, mission.params.formation_tolerance
    offsets = {f.name: np.asarray(f.offsets, dtype=float) for f in mission.formations}
    checked = 0
    least_margin, worst_error = math.inf, 0.0
    for x in run.word:
        if x.time_reached is None or x.formation not in offsets:
            continue
        checked += 1
        k = int(np.searchsorted(run.times, x.time_reached))
        samples = [_arrival(grid, offsets, x, run.positions[i]) for i in (k, k - 1, k + 1)
                   if 0 <= i < len(run.times)]
        good = [a for a in samples if a.ok(tolerance)]
        best = good[0] if good else samples[0]
        least_margin, worst_error = min(least_margin, best.margin), max(worst_error, best.error)
        if good:
            continue
        where = ("its centroid is in the cell" if best.in_cell else
                 f"its centroid is {-best.margin:.3f} m outside that cell")
        shape = f"formation error {best.error:.3f} m (tol {tolerance})"
        if best.nearest != x.formation:
            shape += f", closer to '{best.nearest}'"
        found.add("arrival", FAILURE, f"letter {x.step} claims {x.cell} {x.formation} reached "
                                      f"at t = {x.time_reached:.2f} s, but {where}; {shape}",
                  x.time_reached, x.step)
    found.row("arrival", f"{checked} reached letter(s), judged by the positions: centroid "
                         f"at least {least_margin if checked else 0.0:.3f} m inside its cell, "
                         f"formation error <= {worst_error:.3f} m (tol {tolerance})")
    return {"min_arrival_cell_margin": least_margin if checked else math.inf}


def check_qp(mission: Mission, run: Run, found: Findings) -> Stats:
    if run.qp_failures > 0:
        found.add("qp", WARNING, f"{run.qp_failures} of {run.qp_solves} QP solves failed "
                                 "(the controller stopped the robots for those samples)")
    counts = run.qp_mode_counts()
    if counts is None:
        found.row("qp", f"{run.qp_solves} solves, {run.qp_failures} stops")
        return {}
    found.row("qp", f"{run.qp_solves} solves: {counts['certified']} certified, "
                    f"{counts['uncertified']} uncertified, {counts['fallback']} fallback, "
                    f"{run.qp_failures} stops")
    total = max(1, sum(counts.values()))
    return {f"{mode}_share": n / total for mode, n in counts.items()}


def certified_shares(run: Run) -> tuple[float | None, ...]:
    """Per letter: the share of its control steps (from time_chosen until time_reached, or
    the end of the run) under the fixed-time certificate; None without samples or modes."""
    if run.qp_modes is None:
        return tuple(None for _ in run.word)
    modes = np.asarray(run.qp_modes)
    shares: list[float | None] = []
    for x in run.word:
        a = int(np.searchsorted(run.times, x.time_chosen))
        end = x.time_reached if x.time_reached is not None else math.inf
        b = int(np.searchsorted(run.times, end))
        steps = modes[a:b]
        steps = steps[steps != HELD]  # held samples are no solve
        shares.append(float(np.mean(steps == 0)) if steps.size else None)
    return tuple(shares)


def check_certificate(mission: Mission, run: Run, found: Findings) -> Stats:
    shares = [(x.step, s) for x, s in zip(run.word, certified_shares(run), strict=True)
              if s is not None]
    if not shares:
        found.row("certificate", "no control step recorded with its certificate")
        return {}
    full = sum(1 for _, s in shares if s == 1.0)
    step, least = min(shares, key=lambda item: (item[1], item[0]))
    detail = f"{full} of {len(shares)} moves entirely under the fixed-time certificate"
    if full < len(shares):
        detail += f"; least: letter {step}, {least:.0%} of its steps"
    found.row("certificate", detail)
    return {"moves_certified_share": full / len(shares), "min_move_certified_share": least}


PHYSICAL_CHECKS = (check_separation, check_obstacles, check_boundary, check_speed,
                   check_motion, check_settle, check_arrival, check_qp, check_certificate)
"""In CHECK_ORDER; each records its findings and row and returns what it measured."""
