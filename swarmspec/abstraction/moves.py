"""One abstract move carried out by the controller's own code, from its worst-case starts.

The runtime hands a move a -> b over from wherever the swarm arrived at a: the centroid
anywhere within `goal_tolerance` of a's centre, every pair within `formation_tolerance` of
a's formation, and the previous move's box still in force until every robot is inside the
box of a -> b (`controller.runtime.Refinement`). `worst_starts` lists the arrivals that
bound that set (docs/semantics.md says why these); `MoveChecker` simulates the move with a
`Refinement` from each of them and says whether it arrives within `settle_time`.

Two facts keep this cheap and exact (docs/semantics.md):

* boxes: in the default ("split") QP every free-space row is ``dh u >= -gamma max(h, 0)``
  with a fixed rate, and the cost is strictly convex. So when the free-space solution
  satisfies a box's rows it *is* the solution inside that box. One simulation without a box
  per move kind and start, replayed against the rows of each box it meets, decides every
  box that does not bind; only a binding box is simulated itself.
* moves keeping the formation: in free space the optimum is a rigid translation (the
  formation rows are inside their sets, rigid motion satisfies them and the collision rows,
  and equal velocities minimise the cost for a given centroid velocity), so a start with a
  deformed formation follows the undeformed start's trajectory, shifted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmspec.abstraction.outcomes import OutcomeStore, Stored
from swarmspec.controller.params import QpParams
from swarmspec.controller.program import Box, QpMode, State
from swarmspec.controller.runtime import Refinement, inside, qp_mode
from swarmspec.mission import Mission

DT = 0.02
"""Time step of the check [s]: the barriers are exact in discrete time up to 1/max_barrier_rate."""
LIMIT = 1.0
"""A move passes if it arrives within LIMIT x settle_time (the monitor allows 1.05 x)."""
MARGIN = 0.999
"""Starts are placed this fraction of the way to the tolerances (inside the accepted set)."""
STOPPED = 1e-9
"""Speed [m/s] below which a swarm that has not arrived is stuck for good (a feedback law)."""
CELL = (0, 0)
"""The source cell every move is simulated at (`MoveChecker.outcome`)."""
ROW_TOLERANCE = 1e-7
"""Slack allowed when replaying a free-space step against a box's rows [m/s]."""


@dataclass(frozen=True)
class Start:
    """A worst-case arrival at the source state: centroid offset and formation deformation."""

    offset: tuple[float, float]
    """Centroid displacement from the cell centre [m]."""
    deformation: str
    """"none", "rotated +", "rotated -", "expanded" or "contracted"."""

    def describe(self, direction: tuple[float, float] | None) -> str:
        """In words, e.g. 'the centroid 0.15 m behind the cell centre, formation rotated +'."""
        dx, dy = self.offset
        distance = math.hypot(dx, dy)
        if distance == 0.0:
            where = "the centroid on the cell centre"
        elif direction is not None and dx * direction[0] + dy * direction[1] < 0:
            where = f"the centroid {distance:.2f} m behind the cell centre"
        elif direction is not None and abs(dx * direction[0] + dy * direction[1]) < 1e-12:
            where = f"the centroid {distance:.2f} m beside the cell centre"
        else:
            where = f"the centroid {distance:.2f} m off the cell centre"
        shape = "" if self.deformation == "none" else f", formation {self.deformation}"
        return where + shape


@dataclass(frozen=True)
class Outcome:
    """How one move went from one start."""

    arrived: float | None
    """Seconds until the target was reached (None: not within the limit)."""
    stuck: bool
    """The controller stopped, or the swarm stood still before arriving."""
    handover: bool
    """Every robot entered the move's box before arrival."""
    modes: tuple[int, ...]
    """Steps per QP mode, indexed by `QpMode` (certified, uncertified, fallback, stop)."""
    distance: float
    """Centroid distance to the target at the start [m]."""

    def ok(self, limit: float) -> bool:
        return self.arrived is not None and self.arrived <= limit and self.handover


@dataclass
class Trace:
    """A simulated move relative to the source cell's centre."""

    x: np.ndarray
    """(T, r, 2) positions at the start of each step."""
    u: np.ndarray
    """(T, r, 2) commands."""
    outcome: Outcome
    handover_step: int | None


def _deformations(offsets: np.ndarray, separation: float, d_f: float
                  ) -> dict[str, np.ndarray]:
    """The formation bent as far as formation_tolerance allows: rotated both ways, expanded,
    contracted (when that keeps the robots apart)."""
    out = {"none": offsets}
    r = len(offsets)
    if r < 2:
        return out
    i, j = np.triu_indices(r, 1)
    pair = np.linalg.norm(offsets[i] - offsets[j], axis=1)
    longest, shortest = float(pair.max()), float(pair.min())
    if longest <= 0.0:
        return out
    theta = 2.0 * math.asin(min(1.0, MARGIN * d_f / (2.0 * longest)))
    for name, angle in (("rotated +", theta), ("rotated -", -theta)):
        c, s = math.cos(angle), math.sin(angle)
        out[name] = offsets @ np.array([[c, s], [-s, c]])
    scale = MARGIN * d_f / longest
    out["expanded"] = offsets * (1.0 + scale)
    if shortest * (1.0 - scale) >= separation:
        out["contracted"] = offsets * (1.0 - scale)
    return out


def worst_starts(mission: Mission, a: State, b: State) -> list[Start]:
    """The arrivals at `a` from which the move a -> b is checked.

    Moves: the centroid on the centre, `goal_tolerance` behind it (the farthest start) and
    beside it on both sides, each with every deformation. Switches: the exact formation and
    each deformation with the centroid on the centre, and the exact formation with the
    centroid `goal_tolerance` off in each axis direction."""
    d_g = MARGIN * mission.params.goal_tolerance
    names = list(_deformations(np.asarray(mission.formation(a[1]).offsets, dtype=float),
                               mission.params.separation, mission.params.formation_tolerance))
    (c0, r0), (c1, r1) = a[0], b[0]
    if (c0, r0) != (c1, r1):
        ex, ey = c1 - c0, r1 - r0
        offsets = [(0.0, 0.0), (-d_g * ex, -d_g * ey), (-d_g * ey, d_g * ex),
                   (d_g * ey, -d_g * ex)]
        return [Start(o, n) for o in offsets for n in names]
    axes = [(d_g, 0.0), (-d_g, 0.0), (0.0, d_g), (0.0, -d_g)]
    return [Start((0.0, 0.0), n) for n in names] + [Start(o, "none") for o in axes]


class MoveChecker:
    """Simulates abstract moves with the controller's `Refinement`; remembers every answer
    (keys relative to the source cell, so equal neighbourhoods share them)."""

    def __init__(self, mission: Mission, store: OutcomeStore | None = None) -> None:
        self.mission = mission
        self.store = store or OutcomeStore(None)
        self.params = mission.params
        self.limit = LIMIT * self.params.settle_time
        formations = {f.name: np.asarray(f.offsets, dtype=float) for f in mission.formations}
        self.refinement = Refinement(mission.grid, formations, self.params)
        self.runs = 0
        self._bent = {f.name: _deformations(formations[f.name], self.params.separation,
                                            self.params.formation_tolerance)
                      for f in mission.formations}
        self._traces: dict[tuple[object, ...], Trace] = {}
        self._boxed: dict[tuple[object, ...], Outcome] = {}
        self._start_arrays: dict[tuple[str, int], tuple[list[Start], np.ndarray,
                                                        np.ndarray]] = {}
        """Per formation and list of starts (kept alive here, so its id stays its own):
        the starts' shapes (S, r, 2) and centroid offsets (S, 2)."""
        # the shortcut is exact only where box rows have a fixed rate and the robots follow
        # their commands at once, from exact positions
        self.shortcut = (self.params.clf == "split" and self.params.velocity_lag <= 0
                         and self.params.position_noise <= 0)
        self.plant = Plant.declared(self.params)

    def box(self, a: State, b: State) -> Box:
        """The box the controller gives the QP for the move a -> b."""
        return self.refinement.move_box(a, b)

    def inside(self, a: State, start: Start, box: Box) -> bool:
        """`start` at `a` has every robot inside `box`."""
        return inside(self.start_positions(a, start), box)

    def inside_each(self, a: State, starts: list[Start], box: Box) -> bytes:
        """Per start (as one byte each): `inside(a, start, box)`, for many starts at once."""
        key = (a[1], id(starts))
        if key not in self._start_arrays:
            bent = self._bent[a[1]]
            self._start_arrays[key] = (starts, np.stack([bent[s.deformation] for s in starts]),
                                       np.array([s.offset for s in starts], dtype=float))
        _, shapes, offsets = self._start_arrays[key]
        # the same sums as start_positions: offsets + (centre + offset), per start
        x = shapes + (np.asarray(self.mission.grid.center(a[0])) + offsets)[:, None, :]
        within: np.ndarray = np.all((x[..., 0] >= box[0]) & (x[..., 1] >= box[1])
                                    & (x[..., 0] <= box[2]) & (x[..., 1] <= box[3]), axis=1)
        return bytes(within.tobytes())

    def relative(self, a: State, old: Box, new: Box) -> tuple[float, ...]:
        """The boxes `old` and `new` relative to the centre of a's cell, as outcomes are
        remembered."""
        return _relative(self.mission.grid.center(a[0]), old, new)

    def start_positions(self, a: State, start: Start) -> np.ndarray:
        """Absolute robot positions of `start` at the source state `a`."""
        centre = self.mission.grid.center(a[0])
        return np.asarray(self._bent[a[1]][start.deformation]
                          + (centre[0] + start.offset[0], centre[1] + start.offset[1]))

    def outcome(self, a: State, b: State, start: Start, old: Box | None) -> Outcome | None:
        """How a -> b goes from `start` with `old` the box in force at arrival (None: the
        robots are inside the move's own box); None when that start cannot occur there."""
        new = self.box(a, b)
        x0 = self.start_positions(a, start)
        if old is None or inside(x0, new):
            old = new
            if not inside(x0, new):
                return None
        elif not inside(x0, old):
            return None
        key = self._key(a, b, start)
        rel = _relative(self.mission.grid.center(a[0]), old, new)
        boxed_key = (*key, start.deformation, *rel)
        if boxed_key not in self._boxed:
            stored = decoded(self.store.get("outcome", boxed_key))
            if stored is None:
                stored = self._simulated(a, b, start, key, rel)
                self.store.put("outcome", boxed_key, encoded(stored))
            self._boxed[boxed_key] = stored
        return self._boxed[boxed_key]

    def _simulated(self, a: State, b: State, start: Start, key: tuple[object, ...],
                   rel: tuple[float, ...]) -> Outcome:
        """The outcome of a -> b from `start`, simulated in the frame of the source cell
        (that cell at CELL, the boxes `rel` from its centre): a function of the key alone,
        wherever the move is on the map."""
        (c0, r0), (c1, r1) = a[0], b[0]
        a, b = (CELL, a[1]), ((CELL[0] + c1 - c0, CELL[1] + r1 - r0), b[1])
        centre = self.mission.grid.center(CELL)
        old, new = _absolute(centre, rel)
        x0 = self.start_positions(a, start)
        trace = self._free(a, b, start, key) if self.shortcut else None
        # a move that has arrived before its first step (a switch between formations with
        # the same offsets) has no samples to replay: it is simulated in its boxes
        if trace is not None and len(trace.x):
            shift = x0 - np.asarray(centre) - trace.x[0]
            result = _replay(trace, shift, *_relative_boxes(centre, old, new),
                             self.params.barrier_rate)
            if result is not None:
                return result
        return self.simulate(x0, a, b, old, new).outcome

    def _key(self, a: State, b: State, start: Start) -> tuple[object, ...]:
        """A free-space simulation's key: the kind of move and the start it needs."""
        (c0, r0), (c1, r1) = a[0], b[0]
        moving = (c0, r0) != (c1, r1)
        # a move keeping the formation: the deformed starts follow the undeformed one
        deformation = "none" if moving and a[1] == b[1] else start.deformation
        offset = (float(v) for v in np.round(start.offset, 9))
        return (a[1], b[1], c1 - c0, r1 - r0, *offset, deformation)

    def _free(self, a: State, b: State, start: Start, key: tuple[object, ...]) -> Trace:
        if key not in self._traces:
            centre = np.asarray(self.mission.grid.center(a[0]))
            x0 = self.start_positions(a, Start(start.offset, str(key[-1])))
            trace = self.simulate(x0, a, b, None, None)
            trace.x = trace.x - centre
            self._traces[key] = trace
        return self._traces[key]

    def simulate(self, x0: np.ndarray, a: State, b: State, old: Box | None,
                  new: Box | None) -> Trace:
        """Run the move with the controller's code, one step of the declared plant (`Plant`)
        at a time, until it arrives."""
        self.runs += 1
        ref = self.refinement
        ref.start(a, old)
        ref.steer(b, new, x0)
        x = np.array(x0, dtype=float)
        xs, us = [], []
        modes = [0] * len(QpMode)
        arrived = handover = None
        stuck = False
        plant = self.plant
        v = np.zeros_like(x)
        for k in range(int(self.limit / plant.step + 1e-9) + 1):
            if handover is None and ref.box == new:
                handover = k
            if ref.reached(x):
                arrived = k * plant.step
                break
            result = ref.command(x)
            if handover is None and ref.box == new:
                handover = k
            modes[qp_mode(result)] += 1
            xs.append(x.copy())
            us.append(result.u)
            if not result.ok or not plant.moving(v, result.u):
                stuck = True  # u = k(x) = 0 at rest keeps x where it is: it never arrives
                break
            x, v = plant.advance(x, v, result.u)
        distance = float(np.linalg.norm(np.mean(x0, axis=0) - ref.waypoint))
        outcome = Outcome(arrived, stuck, handover is not None or new is None, tuple(modes),
                          distance)
        shape = (0, *x.shape)
        return Trace(np.array(xs).reshape(-1, *x.shape) if xs else np.zeros(shape),
                      np.array(us).reshape(-1, *x.shape) if us else np.zeros(shape),
                      outcome, handover)


@dataclass(frozen=True)
class Plant:
    """The robots as the mission declares them, for the check: commands held for `step`
    seconds, the velocity following them with the time constant `lag` (`gain`: how far one
    step moves it towards the command, the controller's own `QpParams.lag_gain`)."""

    step: float
    lag: float
    gain: float = 1.0

    @classmethod
    def declared(cls, params: QpParams) -> Plant:
        if params.velocity_lag > 0:  # one step per call, as the controller predicts them
            return cls(params.control_period, params.velocity_lag, params.lag_gain)
        # without a lag the check keeps its own step (DT) unless the controller is slower
        return cls(max(DT, params.control_period), 0.0)

    def moving(self, v: np.ndarray, u: np.ndarray) -> bool:
        """The robots still move: a command, or (under a lag) a velocity not yet decayed."""
        return bool(np.abs(u).max() > STOPPED or self.lag > 0 and np.abs(v).max() > STOPPED)

    def advance(self, x: np.ndarray, v: np.ndarray, u: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities one step later (the lag's exact solution for a held u)."""
        if self.lag <= 0:
            return x + self.step * u, u
        moved = self.lag * self.gain
        return x + moved * v + (self.step - moved) * u, v + self.gain * (u - v)


def _relative(centre: tuple[float, float], old: Box, new: Box) -> tuple[float, ...]:
    cx, cy = centre
    return tuple(round(v, 9) for box in (old, new)
                 for v in (box[0] - cx, box[1] - cy, box[2] - cx, box[3] - cy))


def _absolute(centre: tuple[float, float], rel: tuple[float, ...]) -> tuple[Box, Box]:
    """The boxes (old, new) given relative to `centre` by `_relative`."""
    cx, cy = centre
    old, new = (tuple(v + c for v, c in zip(rel[i:i + 4], (cx, cy, cx, cy), strict=True))
                for i in (0, 4))
    return (old[0], old[1], old[2], old[3]), (new[0], new[1], new[2], new[3])


def encoded(outcome: Outcome) -> Stored:
    """The outcome as JSON data (`decoded` reads it back exactly)."""
    return [outcome.arrived, outcome.stuck, outcome.handover, list(outcome.modes),
            outcome.distance]


def decoded(stored: Stored | None) -> Outcome | None:
    """The outcome `encoded` wrote, or None for anything else (a damaged store)."""
    if not isinstance(stored, list) or len(stored) != 5:
        return None
    arrived, stuck, handover, modes, distance = stored
    numbers = (int, float)
    if not (arrived is None or isinstance(arrived, numbers)) or not isinstance(
            distance, numbers) or not isinstance(stuck, bool) or not isinstance(
            handover, bool) or not isinstance(modes, list) or len(modes) != len(QpMode) \
            or not all(isinstance(m, int) for m in modes):
        return None
    return Outcome(None if arrived is None else float(arrived), stuck, handover,
                   tuple(modes), float(distance))


def _relative_boxes(centre: tuple[float, float], old: Box, new: Box
                    ) -> tuple[np.ndarray, np.ndarray]:
    c = np.array([centre[0], centre[1], centre[0], centre[1]])
    return np.asarray(old) - c, np.asarray(new) - c


def _replay(trace: Trace, shift: np.ndarray, old: np.ndarray, new: np.ndarray,
            gamma: float) -> Outcome | None:
    """The free-space trace (shifted per robot) inside boxes `old` -> `new`, if no box row
    would have bound on the way (then it is the boxed trajectory itself); else None."""
    x = trace.x + shift
    u = trace.u
    if x.shape[0] == 0:
        return None  # arrived before any command: simulate it (nothing to replay)
    within_new = _inside_steps(x, new)
    handover = int(np.argmax(within_new)) if within_new.any() else x.shape[0]
    box = np.where((np.arange(x.shape[0]) >= handover)[:, None], new[None, :], old[None, :])
    lo, hi = box[:, None, :2], box[:, None, 2:]
    # rows u >= -gamma max(x - lo, 0) and u <= gamma max(hi - x, 0), per axis
    low_ok = u >= -gamma * np.maximum(x - lo, 0.0) - ROW_TOLERANCE
    high_ok = u <= gamma * np.maximum(hi - x, 0.0) + ROW_TOLERANCE
    if not (low_ok.all() and high_ok.all()):
        return None
    outcome = trace.outcome
    if handover >= x.shape[0] and outcome.arrived is not None:
        return Outcome(outcome.arrived, outcome.stuck, False, outcome.modes, outcome.distance)
    return outcome


def _inside_steps(x: np.ndarray, box: np.ndarray) -> np.ndarray:
    """Per step: every robot of x (T, r, 2) is inside `box`."""
    within: np.ndarray = np.all((x[..., 0] >= box[0]) & (x[..., 1] >= box[1])
                                & (x[..., 0] <= box[2]) & (x[..., 1] <= box[3]), axis=1)
    return within
