"""The controller that runs on the robot: strategy stepper plus refinement QP.

This file is embedded verbatim (everything after its imports) into every
generated controller module, after `params.py`, `rows.py`, `qp.py` and `program.py`, so it
imports only the standard library, numpy, casadi and scipy (the names it takes from
those files are pasted before it). The library runs the very same code by importing the
generated module; `tests/test_codegen.py` checks that the embedded text is
identical to this file.
"""

import os
import sys
from collections.abc import Callable, Mapping
from functools import cache

import numpy as np

from swarmspec.controller.params import QpParams, param_specs
from swarmspec.controller.program import (
    NOT_ADMISSIBLE,
    PLACEMENT_TOLERANCE,
    Box,
    Edge,
    Program,
    QpMode,
    State,
    Valuation,
    Workspace,
)
from swarmspec.controller.qp import FormationQp, QpResult, reached

VIOLATION_MODES = ("raise", "hold")


class AssumptionViolation(Exception):  # noqa: N818 (the name is fixed by the controller API)
    """The inputs broke an assumption of the mission, so no guarantee applies."""


class OffPath(AssumptionViolation):  # noqa: N818 (named like AssumptionViolation)
    """The swarm is where no move of the strategy takes it: its centroid left the cells of the
    current move (pushed, or the positions are wrong), so no guarantee applies."""


FIXED_BY_MISSION = tuple(name for name, spec in param_specs().items()
                         if spec.block is not None and name != "solver")
"""The mission's parameters a controller may not override: synthesis checked every move with
their values (a new value needs the .swarm file changed and recompiled). The solver, and the
options only the Python API sets (e.g. `clf="paper"` to reproduce the paper's rows), may be
overridden; the certificate counters in `stats` then say how the run went."""


def _check_value(name: str, value: object, domain: tuple[object, ...]) -> object:
    if domain == (False, True):
        if isinstance(value, (bool, np.bool_)):
            return bool(value)
        raise ValueError(f"input '{name}' is a bool; got {value!r}")
    if isinstance(value, str) and value in domain:
        return value
    allowed = ", ".join(repr(v) for v in domain)
    raise ValueError(f"input '{name}' must be one of {allowed}; got {value!r}")


def qp_mode(result: QpResult) -> QpMode:
    """What the step of one QP result was."""
    if not result.ok:
        return QpMode.STOP
    if result.fallback:
        return QpMode.FALLBACK
    return QpMode.CERTIFIED if result.certified else QpMode.UNCERTIFIED


def _point(p: np.ndarray) -> str:
    """A position for messages, in metres with millimetres (absurd ones kept short)."""
    return "(" + ", ".join(f"{v:.3f}" if abs(v) < 1e6 else f"{v:.3g}"
                           for v in (float(p[0]), float(p[1]))) + ")"


def _checked_params(program: Program, overrides: Mapping[str, object]) -> QpParams:
    """The mission's QP parameters with the controller's overrides: each checked against its
    range, and none that changes what synthesis verified (FIXED_BY_MISSION)."""
    compiled = QpParams(**program.qp)
    params = QpParams(**{**program.qp, **overrides})
    params.validate()
    changed = sorted(k for k in overrides
                     if k in FIXED_BY_MISSION and getattr(params, k) != getattr(compiled, k))
    if changed:
        k = changed[0]
        raise ValueError(f"{k}={overrides[k]!r} changes what synthesis verified: the mission "
                         f"was checked with {k} = {getattr(compiled, k)!r}; set it in the .swarm "
                         "file and recompile")
    return params


def slot_assignment(x: np.ndarray, offsets: np.ndarray, keep: tuple[int, ...]) -> tuple[int, ...]:
    """Robot i -> slot of the formation `offsets`: the assignment with the least total squared
    distance from the robots' centroid-relative positions to the centroid-relative slots
    (scipy's linear_sum_assignment); `keep` when it is as short. With this rule the robots'
    straight paths to their slots never cross (docs/semantics.md)."""
    rel = x - x.mean(axis=0)
    slots = offsets - offsets.mean(axis=0)
    # rounded, so that ties (symmetric formations) break the same way in every cell
    cost = np.round(((rel[:, None, :] - slots[None, :, :]) ** 2).sum(axis=2), 9)
    kept = float(cost[np.arange(len(keep)), list(keep)].sum())
    if kept <= float(cost.min(axis=1).sum()):  # every robot already at its nearest slot
        return keep
    robots, chosen = _linear_sum_assignment()(cost)
    best = float(cost[robots, chosen].sum())
    if kept <= best + 1e-12 * (1.0 + best):
        return keep
    return tuple(int(c) for c in chosen[np.argsort(robots)])


@cache
def _linear_sum_assignment() -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """scipy's linear_sum_assignment, loaded when an assignment first needs it and as cheaply
    as it can be: `import scipy.optimize` imports all of scipy.optimize and scipy.linalg
    (half a second or more), while the function is the one name of the extension module
    scipy.optimize._lsap (numpy's C API, nothing else), loaded here on its own. Where scipy
    is laid out otherwise, the ordinary import."""
    if "scipy.optimize" not in sys.modules:
        import importlib.machinery
        import importlib.util

        import scipy

        name = "scipy.optimize._lsap"
        folder = os.path.join(os.path.dirname(scipy.__file__), "optimize")
        for suffix in importlib.machinery.EXTENSION_SUFFIXES:
            path = os.path.join(folder, f"_lsap{suffix}")
            if os.path.isfile(path):
                loader = importlib.machinery.ExtensionFileLoader(name, path)
                spec = importlib.util.spec_from_file_location(name, path, loader=loader)
                if spec is None:
                    break
                module = importlib.util.module_from_spec(spec)
                loader.exec_module(module)
                found = getattr(module, "linear_sum_assignment", None)
                if callable(found):
                    return found  # type: ignore[no-any-return]  # an extension attribute
                break
    from scipy.optimize import linear_sum_assignment

    return linear_sum_assignment  # type: ignore[no-any-return]  # scipy has no stubs


def centroid(x: np.ndarray) -> tuple[float, float]:
    """The mean of the rows of `x` (r, 2), as x.mean(axis=0) computes it (the sum, then one
    division), without numpy's Python-level mean."""
    sx, sy = x.sum(axis=0).tolist()
    return sx / len(x), sy / len(x)


def inside(x: np.ndarray, box: Box | None) -> bool:
    """Every robot centre of `x` (r, 2) is in `box`."""
    if box is None:
        return False
    (xmin, ymin), (xmax, ymax) = x.min(axis=0).tolist(), x.max(axis=0).tolist()
    return bool(box[0] <= xmin and box[1] <= ymin and xmax <= box[2] and ymax <= box[3])


class Refinement:
    """Carries out one abstract move after the other: the QP, the free-space box of the move
    and the hand-over between moves. The controller, the feasibility stage and (through the
    controller) the simulator all use this one rule.

    During the move a -> b the QP keeps the robots in the obstacle-free box of a -> b
    (`Workspace.move_box`); the previous move's box stays in force until every robot is inside
    the new one, so the robots are always in some obstacle-free box. At the start of the move
    the robots are assigned to the slots of b's formation (`slot_assignment`; with
    `params.assignment == "fixed"` robot i always takes slot i). A stay (b = a) keeps the box
    and the assignment it has.
    """

    def __init__(self, workspace: Workspace, formations: Mapping[str, np.ndarray],
                 params: QpParams) -> None:
        self.workspace = workspace
        self.formations = {name: np.asarray(f, dtype=float) for name, f in formations.items()}
        self.params = params
        self._qp: FormationQp | None = None
        self.target: State | None = None
        self.box: Box | None = None
        self.next_box: Box | None = None
        self.waypoint: tuple[float, float] = (0.0, 0.0)
        self.offsets = np.zeros((params.robots, 2))
        self.assignment: tuple[int, ...] = tuple(range(params.robots))
        """Robot i -> the slot of the target formation it is steered to."""
        self.velocity = np.zeros((params.robots, 2))
        """The robots' velocities as the declared lag model predicts them from the commands
        (one command per control_period)."""
        self.last_command = np.zeros((params.robots, 2))
        """The last command (max_accel bounds the next one's change)."""
        self._boxes: dict[Edge, Box] = {}

    @property
    def qp(self) -> FormationQp:
        """The refinement QP, compiled on first use (a feasibility check answered from its
        store needs only the boxes)."""
        if self._qp is None:
            self._qp = FormationQp(self.params)
        return self._qp

    def nominal(self, state: State) -> np.ndarray:
        """Robot positions (r, 2) of `state`: the cell's centre plus the formation's offsets."""
        return self.workspace.place(state[0], self.formations[state[1]])

    def move_box(self, a: State, b: State) -> Box:
        """Obstacle-free box for robot centres during the abstract move a -> b."""
        if (a, b) not in self._boxes:
            points = np.vstack([self.nominal(a), self.nominal(b)])
            self._boxes[a, b] = self.workspace.move_box(points, self.params.radius)
        return self._boxes[a, b]

    def start(self, state: State, box: Box | None, x: np.ndarray | None = None) -> None:
        """Rest at `state` inside `box` (None: no box, free space), the robots at `x` assigned
        to its slots (None: robot i in slot i)."""
        self.box = box
        self.assignment = tuple(range(self.params.robots))
        self.velocity = np.zeros((self.params.robots, 2))
        self.last_command = np.zeros((self.params.robots, 2))
        self.steer(state, box, x)

    def begin(self, state: State, target: State, x: np.ndarray) -> None:
        """A new abstract move from `state` (just reached, the robots at `x`) to `target`."""
        if target == state:
            self.steer(target, self.next_box)
        else:
            self.steer(target, self.move_box(state, target), x)

    def steer(self, target: State, box: Box | None, x: np.ndarray | None = None) -> None:
        """Steer to `target`; `box` takes over once every robot is inside it. With the robots'
        positions `x`, assign them to the target formation's slots (else keep the assignment)."""
        self.next_box = box
        self.target = target
        self.waypoint = self.workspace.center(target[0])
        slots = self.formations[target[1]]
        if x is not None and self.params.assignment == "optimal":
            self.assignment = slot_assignment(x, slots, self.assignment)
        self.offsets = slots[list(self.assignment)]

    def reached(self, x: np.ndarray) -> bool:
        """The swarm is at the target: centroid within goal_tolerance of the cell centre and
        every pair within formation_tolerance of the formation (each less what the declared
        position noise can hide: `QpParams.arrival_tolerances`)."""
        return reached(x, self.waypoint, self.offsets, *self.params.arrival_tolerances)

    def command(self, x: np.ndarray) -> QpResult:
        """One control step from positions `x`: hand the box over if every robot is in the new
        one, then solve the QP (or its fallback)."""
        if self.next_box != self.box and inside(x, self.next_box):
            self.box = self.next_box
        p = self.params
        if p.velocity_lag <= 0 and p.max_accel is None:
            return self.qp.solve(x, self.waypoint, self.offsets, self.box)
        result = self.qp.solve(x, self.waypoint, self.offsets, self.box,
                               lead=x + p.velocity_lag * self.velocity, previous=self.last_command)
        self.last_command = result.u
        # the lag model over one period, as the robots will follow this command
        self.velocity += p.lag_gain * (result.u - self.velocity)
        return result


class SwarmController:
    """Feedback law u = k(x) that follows the synthesized strategy.

    Each call of `step` checks whether the swarm has reached the current
    target (centroid within goal_tolerance of the cell centre and every pair
    within formation_tolerance of the formation). If so the abstract step is
    over: the inputs are read, the strategy picks the next target, and the
    QP steers towards it (`Refinement`).
    """

    def __init__(self, program: Program, *, on_assumption_violation: str = "raise",
                 **qp_overrides: object) -> None:
        if on_assumption_violation not in VIOLATION_MODES:
            raise ValueError(f"on_assumption_violation must be 'raise' or 'hold'; "
                             f"got {on_assumption_violation!r}")
        known = set(QpParams.__dataclass_fields__)
        unknown = sorted(set(qp_overrides) - known)
        if unknown:
            raise ValueError(f"unknown controller option '{unknown[0]}'; the options are "
                             f"on_assumption_violation, {', '.join(sorted(known))}")
        self.program = program
        self.on_assumption_violation = on_assumption_violation
        self.params = _checked_params(program, qp_overrides)
        self.refinement = Refinement(program.workspace, {
            name: program.offsets(name) for name in program.formation_names}, self.params)
        self.qp = self.refinement.qp
        self.robots = self.params.robots
        self.stats: dict[str, int] = {}
        self.violations: list[str] = []
        """Messages of the assumption violations seen in "hold" mode (the first 100)."""
        self._clear_stats()
        self.state: State | None = None
        self.target: State | None = None
        self.last_qp: QpResult | None = None
        self._node: int | None = None
        self._entered: Valuation | None = None
        self._reached_memo: tuple[object, np.ndarray, bool] | None = None

    @property
    def assignment(self) -> tuple[int, ...]:
        """Robot i -> the slot of the target formation it is steered to."""
        return self.refinement.assignment

    # -- inputs and positions -------------------------------------------------------
    def _valuation(self, inputs: Mapping[str, object]) -> Valuation:
        if not isinstance(inputs, Mapping):
            raise ValueError(f"inputs must be a dict of input name -> value; got "
                             f"{type(inputs).__name__}")
        names = self.program.input_names
        for key in inputs:
            if key not in names:
                expected = ", ".join(names) if names else "none"
                raise ValueError(f"unknown input {key!r}; the mission's inputs are: {expected}")
        values = []
        for name, domain in zip(names, self.program.input_domains, strict=True):
            if name not in inputs:
                raise ValueError(f"missing input '{name}'")
            values.append(domain.index(_check_value(name, inputs[name], domain)))
        return tuple(values)

    def _positions(self, positions: object) -> np.ndarray:
        """The positions as a float (r, 2) array, checked: real, finite, of that shape and
        with a centroid that does not overflow."""
        try:
            given = np.asarray(positions)
        except (TypeError, ValueError):
            raise ValueError("positions must be an array of shape (robots, 2)") from None
        if given.dtype.kind not in "iuf":
            raise ValueError(f"positions must be real numbers in metres; got an array of "
                             f"{given.dtype}")
        if given.shape != (self.robots, 2):
            raise ValueError(f"positions must have shape ({self.robots}, 2); got {given.shape}")
        x = given.astype(float)
        # the common case in two reductions: no NaN (max and min would be NaN), and no sum
        # of at most 100 robots' coordinates can overflow
        if x.max() < 1e300 and x.min() > -1e300:
            return x
        if not np.isfinite(x).all():
            raise ValueError("positions must be finite numbers")
        with np.errstate(over="ignore"):
            total = x.sum(axis=0)
        if not np.isfinite(total).all():  # e.g. 9e307: finite, but not their centroid
            raise ValueError("positions must be metres within the workspace; their centroid "
                             "overflows")
        return x

    def _check_placement(self, x: np.ndarray) -> None:
        """Every robot's disc in free space and every pair at least `separation` apart (up to
        PLACEMENT_TOLERANCE): what the barriers keep true, so it must hold at the start."""
        p = self.params
        for i, point in enumerate(x):
            problem = self.program.workspace.disc_problem(point, p.radius)
            if problem is not None:
                raise ValueError(f"robot {i} at {_point(point)} {problem}")
        gaps = np.linalg.norm(x[:, None, :] - x[None, :, :], axis=2)
        gaps[np.diag_indices(len(x))] = np.inf
        a, b = (int(k) for k in np.unravel_index(int(np.argmin(gaps)), gaps.shape))
        if gaps[a, b] < p.separation - PLACEMENT_TOLERANCE:
            raise ValueError(f"robots {min(a, b)} and {max(a, b)} are {gaps[a, b]:.3f} m apart; "
                             f"the mission's separation is {p.separation:g} m")

    # -- the API --------------------------------------------------------------------
    def start_positions(self) -> np.ndarray:
        """The first start cell's centre plus the start formation's offsets."""
        p = self.program
        return p.nominal((p.start_cells[0], p.formation_names[p.start_formation]))

    def reset(self, positions: object, inputs: Mapping[str, object]) -> None:
        """Set the initial abstract state from the robots' positions and the inputs."""
        x = self._positions(positions)
        valuation = self._valuation(inputs)
        cell = self.program.workspace.cell_of(x.mean(axis=0))
        starts = self.program.start_cells
        if cell not in starts:
            raise ValueError(f"the robots' centroid {_point(x.mean(axis=0))} is in cell {cell}; "
                             f"the mission starts in {', '.join(map(str, starts))}")
        self._check_placement(x)
        self._clear_stats()
        start = (cell, self.program.formation_names[self.program.start_formation])
        self.state = self.target = start
        self.refinement.start(start, self.refinement.move_box(start, start), x)
        self._node = None
        node = self.program.initial_node(cell, valuation)
        if node is None:
            broken = self.program.broken(start, None, valuation)
            self._violation(f"initial inputs {dict(inputs)!r} break {broken}")
            return
        self._node, self._entered = node, valuation

    def step(self, positions: object, inputs: Mapping[str, object]) -> np.ndarray:
        """Velocities (robots, 2), each of norm <= max_speed, for the current positions."""
        if self.target is None:
            raise ValueError("call reset(positions, inputs) before step()")
        x = self._positions(positions)
        valuation = self._valuation(inputs)
        self._check_on_path(x, centroid(x))
        if self._reached(x):
            self._advance(valuation, x)
        return self._solve(x)

    def at_target(self, positions: object) -> bool:
        """True when the swarm has reached `target`: the next `step` reads the inputs."""
        return self.target is not None and self._reached(self._positions(positions))

    def admissible_inputs(self) -> list[dict[str, object]]:
        """Input values the mission's assumptions allow at the next abstract step."""
        p = self.program
        cell = self.state[0] if self.state else None
        return [p.values(v) for v in p.admissible(self._node, self._entered, cell)]

    # -- internals ------------------------------------------------------------------
    def _clear_stats(self) -> None:
        self.stats.update(qp_solves=0, qp_failures=0, abstract_steps=0, assumption_violations=0,
                          certified=0, uncertified=0, fallbacks=0)
        self.violations.clear()

    def _reached(self, x: np.ndarray) -> bool:
        # at_target() and step() usually see the same positions: decide only once.
        memo = self._reached_memo
        if memo is not None and memo[0] == self.target and (memo[1] == x).all():
            return memo[2]
        result = self.refinement.reached(x)
        self._reached_memo = (self.target, x.copy(), result)
        return result

    def _advance(self, valuation: Valuation, x: np.ndarray) -> None:
        """The abstract step is over: take the strategy's move for these inputs."""
        assert self.target is not None
        self.state = self.target
        if self._node is None or self._entered is None:
            # held at the start: the initial inputs broke an assumption
            node = self.program.initial_node(self.state[0], valuation)
        else:
            node = self.program.next_node(self._node, self._entered, valuation)
        if node is None or node == NOT_ADMISSIBLE:
            shown = self.program.values(valuation)
            broken = self.program.broken(self.state, self._entered if self._node is not None
                                         else None, valuation)
            self._violation(f"inputs {shown!r} break {broken} in state {self.state}")
            return
        self.stats["abstract_steps"] += 1
        self._node, self._entered = node, valuation
        self.target = self.program.output(node)
        self.refinement.begin(self.state, self.target, x)

    def _check_on_path(self, x: np.ndarray, center: tuple[float, float]) -> None:
        """During the move a -> b the centroid travels from a's cell centre to b's: in any
        other cell the swarm was pushed off its path (OffPath; held in "hold" mode, where the
        QP keeps steering it back to the target)."""
        assert self.state is not None and self.target is not None
        workspace = self.program.workspace
        cell = workspace.cell_of(center)
        if cell not in (self.state[0], self.target[0]):
            where = f"in cell {cell}" if workspace.contains(cell) else "outside the workspace"
            self._violation(f"the swarm's centroid {_point(x.mean(axis=0))} is {where}, off "
                            f"its move from {self.state[0]} to {self.target[0]}", OffPath)

    def _violation(self, message: str,
                   kind: type[AssumptionViolation] = AssumptionViolation) -> None:
        if self.on_assumption_violation == "raise":
            raise kind(message)
        self.stats["assumption_violations"] += 1
        if len(self.violations) < 100:
            self.violations.append(message)

    def _solve(self, x: np.ndarray) -> np.ndarray:
        result = self.refinement.command(x)
        self.last_qp = result
        self.stats["qp_solves"] += 1
        self.stats[qp_mode(result).counter] += 1
        return result.u
