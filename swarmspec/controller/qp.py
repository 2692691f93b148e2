"""Control refinement QP of Sec. III-C (eq. swarm_qp): CBF and fixed-time-CLF formation control.

Self-contained: imports only the standard library, numpy and casadi (and the controller
files pasted before it), so that its text can be pasted verbatim into a generated standalone
controller module.

For ``r`` single-integrator robots ``x_i' = u_i`` in the plane the decision vector is
``z = [u_1, ..., u_r, slacks]`` (`rows.Decision`) and the QP is

    min  z^T H z + Q^T z
    s.t. u_i in the regular polygon inscribed in the disc of radius max_speed,
         one fixed-time CLF row for the centroid (h_W = |x_c - w|^2 - d_G^2) and one per
         formation pair (h_F = |x_ij - f_ij|^2 - d_F^2), a = mu pi / (2 T_ud),
         one CBF row per robot pair (h_D = |x_ij|^2 - d_O^2) and per free-space barrier h_O
         (a box, optional half-planes and ellipses),

with the CLF and CBF rows written by the formulation ``params.clf`` picks (rows.py): the
paper's, sharing delta1 and delta2, or the default "split" rows. `QpBuilder` builds each once
as a ``casadi.Function`` around ``casadi.conic``; every step `FormationQp.solve` fills its flat
input (`QpInputs`), makes one call through casadi's zero-copy buffer interface and reads its
flat output (`OutputLayout`). It never raises: when the QP fails it solves the safety fallback
(speed and barrier rows, pulled towards the target), and only when that fails too it returns
the stop command ``u = 0`` with ``ok = False``.
"""

import contextlib
import math
import os
import sys
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple, Self, TypeVar

import casadi as ca
import numpy as np

from swarmspec.controller.params import QpParams
from swarmspec.controller.rows import (
    Decision,
    Form,
    Rows,
    SafetyForm,
    SplitForm,
    accel_rows,
    centroid_clf,
    collision_cbfs,
    collision_cbfs_local,
    formation_clfs,
    free_space_cbfs,
    neighbour_cbfs,
    reference_velocity,
    speed_polygon,
    stages,
)

INACTIVE_HALFPLANE = (0.0, 0.0, -1.0)
"""A half-plane slot ``(nx, ny, b)`` that is always satisfied: h = 0 x - (-1) = 1."""

INACTIVE_ELLIPSE = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""An ellipse slot ``(ex, ey, p11, p12, p22, side)`` with side 0: never constrains."""

NO_BOX = (0.0, 0.0, 0.0, 0.0, 0.0)
"""Box parameter (xmin, ymin, xmax, ymax, on) with on = 0: the box rows never constrain."""


class QpResult(NamedTuple):
    """Outcome of one QP solve.

    u: (r, 2) commands, |u_i| <= max_speed always (zeros when ok is False).
    delta1, delta2: slack values (nan when ok is False or from the fallback; delta2 is
    max_barrier_rate where the barriers run at that fixed rate).
    ok: True when the QP or its fallback succeeded and the solution passed the validity
    check; False means stop (u = 0).
    status: "ok", "fallback: <why the QP failed>" or a short reason for the stop.
    violation: largest scaled constraint violation of the solver's answer.
    certified: the fixed-time certificate holds at this step (delta1 <= 0, no fallback).
    fallback: the command comes from the safety fallback (the QP itself failed).
    """

    u: np.ndarray
    delta1: float
    delta2: float
    ok: bool
    status: str
    violation: float
    certified: bool = False
    fallback: bool = False


def formation_pairs(robots: int, pairs: str = "all") -> list[tuple[int, int]]:
    """Pairs (i, j), i < j, that carry a formation CLF: all pairs, or a star around robot 0."""
    if pairs == "local":
        return [(0, j) for j in range(1, robots)]
    return [(i, j) for i in range(robots) for j in range(i + 1, robots)]


def reached(positions: np.ndarray, waypoint: Sequence[float], offsets: np.ndarray,
            goal_tolerance: float, formation_tolerance: float) -> bool:
    """True when the centroid is within goal_tolerance of waypoint and every pair i<j has
    |x_ij - f_ij| <= formation_tolerance, with f_ij = offsets_i - offsets_j."""
    x = np.asarray(positions, dtype=float).reshape(-1, 2)
    f = np.asarray(offsets, dtype=float).reshape(-1, 2)
    w = np.asarray(waypoint, dtype=float).reshape(2)
    c = x.sum(axis=0) / len(x) - w  # x.mean(axis=0) - w, without numpy's Python-level mean
    if math.sqrt(c.dot(c)) > goal_tolerance:  # np.linalg.norm(c), as it computes it
        return False
    e = x - f
    d = e[:, None, :] - e[None, :, :]
    return bool(np.all(np.hypot(d[..., 0], d[..., 1]) <= formation_tolerance))


def box_halfplanes(box: Sequence[float]) -> list[tuple[float, float, float]]:
    """The four half-planes (nx, ny, b), h = n.x - b >= 0, of box (xmin, ymin, xmax, ymax)."""
    xmin, ymin, xmax, ymax = box
    return [(1.0, 0.0, xmin), (0.0, 1.0, ymin), (-1.0, 0.0, -xmax), (0.0, -1.0, -ymax)]


def disc_obstacle(center: Sequence[float], obstacle_radius: float,
                  robot_radius: float = 0.0) -> tuple[float, float, float, float, float, float]:
    """Ellipse slot keeping robot centres outside the disc inflated by robot_radius:
    h = (x - eta)^T P (x - eta) - 1 >= 0 with P = I / rho^2."""
    p = 1.0 / (obstacle_radius + robot_radius) ** 2
    return (float(center[0]), float(center[1]), p, 0.0, p, 1.0)


def ellipse_region(center: Sequence[float], matrix: np.ndarray,
                   inside: bool = True) -> tuple[float, float, float, float, float, float]:
    """Ellipse slot for E = {x : (x - eta)^T P (x - eta) <= 1}: inside=True keeps robots in E
    (the paper's h_O = 1 - (x - eta)^T P (x - eta)), inside=False keeps them out of E."""
    p = np.asarray(matrix, dtype=float).reshape(2, 2)
    return (float(center[0]), float(center[1]), float(p[0, 0]),
            0.5 * float(p[0, 1] + p[1, 0]), float(p[1, 1]), -1.0 if inside else 1.0)


@contextlib.contextmanager
def _quiet_stdout() -> Iterator[None]:
    """Silence C-level stdout (qpOASES prints a banner whenever it allocates a solver)."""
    try:
        sys.stdout.flush()
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):
        fd = 1
    saved = None
    try:
        saved = os.dup(fd)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    except OSError:
        saved = None
    try:
        yield
    finally:
        if saved is not None:
            os.dup2(saved, fd)
            os.close(saved)


def _solver_options(solver: str) -> dict[str, Any]:
    """Silent, non-raising options for each conic solver."""
    base: dict[str, Any] = {"error_on_fail": False}
    if solver == "qpoases":
        base.update({"printLevel": "none", "sparse": False})
    elif solver == "daqp":
        base.update({"daqp": {"primal_tol": 1e-9}})
    elif solver == "proxqp":
        base.update({"proxqp": {"eps_abs": 1e-9}})
    return base


def fill_slots(target: np.ndarray, rows: Sequence[Sequence[float]] | None, width: int,
               inactive: tuple[float, ...]) -> None:
    """Write `rows` (each `width` numbers) into the first slots of `target`, `inactive` into
    the rest; ValueError when there are more rows than slots."""
    slots = target.size // width
    given = 0 if rows is None else len(rows)
    if given > slots:
        raise ValueError(f"{given} slots given, QP has {slots}")
    if given:
        target[:given * width] = np.asarray(rows, dtype=float).reshape(-1)
    for k in range(given, slots):
        target[k * width:(k + 1) * width] = inactive


# --- the layout of the compiled QP's output ---------------------------------------------

class Answer(NamedTuple):
    """One formulation's answer as casadi expressions, in the order of its flat output: the
    velocities, delta1 (nan in the fallback), delta2 (max_barrier_rate where the barriers run
    at that fixed rate), the largest scaled constraint violation, max_i |u_i|^2 (the polygon
    may leave a rounding excess over max_speed) and the certificate's premise (delta1; inf in
    the fallback, which has no certificate)."""

    u: ca.MX
    delta1: ca.MX
    delta2: ca.MX
    violation: ca.MX
    peak_speed2: ca.MX
    premise: ca.MX


@dataclass(frozen=True)
class OutputLayout:
    """Where each entry of `Answer` sits in the flat output vector of a compiled formulation."""

    velocities: slice
    delta1: int
    delta2: int
    violation: int
    peak_speed2: int
    premise: int
    size: int

    @classmethod
    def for_robots(cls, robots: int) -> Self:
        nu = 2 * robots
        # the 2r velocities first, then one entry per further field of Answer, in its order
        scalars = {name: nu + k for k, name in enumerate(Answer._fields[1:])}
        return cls(velocities=slice(0, nu), size=nu + len(scalars), **scalars)


# --- building: the casadi problem, once per swarm shape --------------------------------------

@dataclass(frozen=True)
class Formulation:
    """One formulation built over the QP's parameters: its decision vector, rows, Hessian,
    data Function (parameters -> A, lba, uba) and conic solver."""

    form: Form
    z: Decision
    rows: Rows
    hessian: ca.DM
    data: ca.Function
    conic: ca.Function


_Symbol = TypeVar("_Symbol", ca.SX, ca.MX)


class QpBuilder:
    """Builds the QP of one swarm shape (robots, formation pairs, collision slots, extra
    half-plane and ellipse slots): the parameter symbols, then per formulation its rows, cost
    and bounds, compiled to casadi Functions. Nothing here runs per control step."""

    def __init__(self, params: QpParams, neighbours: int = 0) -> None:
        self.params = params
        self.neighbours = neighbours
        """Collision slots of the per-robot QP (params.robots is then 1), or 0."""
        self.robots = r = params.robots
        self.local = params.pairs == "local" and r > 1
        # collision CBF rows: one per pair, or in "local" mode local_pairs (3 r unless given)
        # that each step fills with the close pairs
        slots = params.local_pairs if params.local_pairs is not None else 3 * r
        self.slots = min(slots, r * (r - 1) // 2) if self.local else r * (r - 1) // 2
        self.formation_pairs = formation_pairs(r, params.pairs)
        self.symbols, self.names = self._symbols()
        self.sizes = [int(s.numel()) for s in self.symbols]

    def _symbols(self) -> tuple[list[ca.SX], list[str]]:
        """The QP's parameters: state, waypoint, offsets, box, slots (and pair selection)."""
        p, nu = self.params, 2 * self.robots
        symbols = [ca.SX.sym("x", nu), ca.SX.sym("w", 2), ca.SX.sym("offsets", nu),
                   ca.SX.sym("box", 5), ca.SX.sym("halfplanes", 3 * p.halfplanes),
                   ca.SX.sym("ellipses", 6 * p.ellipses)]
        names = ["x", "w", "offsets", "box", "halfplanes", "ellipses"]
        if self.local:
            symbols.append(ca.SX.sym("pair_select", self.slots * self.robots))
            names.append("pair_select")
        if self.neighbours:
            symbols.append(ca.SX.sym("neighbours", 3 * self.neighbours))
            names.append("neighbours")
        if p.max_accel is not None:
            symbols.append(ca.SX.sym("previous", nu))  # the last step's command
            names.append("previous")
        if p.velocity_lag > 0:
            # where the robots come to rest if the command stops now: x + tau v, an exact
            # single integrator under the lag (d/dt (x + tau v) = u), which the CLFs steer
            symbols.append(ca.SX.sym("lead", nu))
            names.append("lead")
        return symbols, names

    def steered(self, args: Sequence[_Symbol]) -> _Symbol:
        """The positions the CLFs and the fallback's reference steer: the lead point under a
        velocity lag, else the positions themselves."""
        return args[self.names.index("lead")] if "lead" in self.names else args[0]

    def formulation(self, form: Form) -> Formulation:
        z = Decision(self.robots, form.slacks)
        rows = self._rows(form, z)
        amat = rows.matrix()
        data = ca.Function("swarm_qp_data", self.symbols, [amat, ca.vertcat(*rows.lower),
                                                           ca.vertcat(*rows.upper)])
        hessian = self._hessian(z)
        solver = self.params.solver
        with _quiet_stdout():
            conic = ca.conic(f"swarm_qp{type(form).__name__.lower()}", solver,
                             {"h": hessian.sparsity(), "a": amat.sparsity()},
                             _solver_options(solver))
        return Formulation(form, z, rows, hessian, data, conic)

    def flat_function(self, f: Formulation) -> ca.Function:
        """The formulation with one flat input and one flat output vector (`OutputLayout`),
        for the zero-copy buffer call."""
        flat_in = ca.MX.sym("p", sum(self.sizes))
        parts = ca.vertsplit(flat_in, [int(v) for v in np.cumsum([0, *self.sizes])])
        return ca.Function("swarm_qp_flat", [flat_in], [ca.vertcat(*self._answer(f, parts))])

    def named_function(self, f: Formulation) -> ca.Function:
        """The formulation with named parameters and outputs (u, delta1, delta2, violation),
        for callers who want to inspect it."""
        mx_in = [ca.MX.sym(n, s.sparsity()) for n, s in zip(self.names, self.symbols, strict=True)]
        answer = self._answer(f, mx_in)
        return ca.Function("swarm_qp", mx_in, [answer.u, answer.delta1, answer.delta2,
                                               answer.violation],
                           self.names, ["u", "delta1", "delta2", "violation"])

    def _rows(self, form: Form, z: Decision) -> Rows:
        r = self.robots
        x, w, off, box, hp, el = self.symbols[:6]
        rows = Rows(z)
        speed_polygon(rows, r, self.params)
        if "previous" in self.names:
            accel_rows(rows, r, self.symbols[self.names.index("previous")], self.params)
        if form.has_clfs:
            # under a lag the CLFs bring the lead point into the middle of the arrival sets
            # (half their tolerance): the robots, which trail it, then enter the sets proper
            # (at the sets' edge they would only creep towards it)
            inner = 0.5 if "lead" in self.names else 1.0
            p = self.params
            lead = self.steered(self.symbols)
            d_g, d_f = p.arrival_tolerances
            centroid_clf(rows, form, lead, w, r, inner * d_g)
            formation_clfs(rows, form, lead, off, self.formation_pairs,
                            inner * d_f / (2.0 if self.local else 1.0))
        if self.local:
            collision_cbfs_local(rows, form, x, self.symbols[6], self.slots, r)
        elif self.neighbours:
            neighbour_cbfs(rows, form, x, self.symbols[self.names.index("neighbours")],
                           self.neighbours)
        else:
            collision_cbfs(rows, form, x, r)
        free_space_cbfs(rows, form, x, box, hp, el, r)
        return rows

    def _hessian(self, z: Decision) -> ca.DM:
        """H of the cost (conic minimises 1/2 z'Hz; the paper writes z'Hz)."""
        p = self.params
        diagonal = z.per_column(2.0 * p.input_weight, {"delta1": 2.0 * p.delta1_weight,
                                                       "delta2": 2.0 * p.delta2_weight})
        return ca.DM(ca.Sparsity.diag(len(diagonal)), diagonal)

    def _bounds(self, f: Formulation) -> tuple[list[float], list[float], list[float]]:
        """Linear cost Q and the bounds of z: |u| components within max_speed, delta1 <= 0
        under the certificate (else free), 0 <= delta2 <= max_barrier_rate."""
        p, z, inf = self.params, f.z, ca.inf
        certified = isinstance(f.form, SplitForm) and f.form.certified
        q = z.per_column(0.0, {"delta1": p.slack_weight, "delta2": 0.0})
        lbx = z.per_column(-p.max_speed, {"delta1": -inf, "delta2": 0.0})
        ubx = z.per_column(p.max_speed, {"delta1": 0.0 if certified else inf,
                                         "delta2": p.barrier_rate})
        return q, lbx, ubx

    def _answer(self, f: Formulation, args: list[ca.MX]) -> Answer:
        """The solver's answer at parameters `args`, as MX: three calls (the rows, the conic
        solver, the check of its answer), each an SX Function, so that the MX virtual machine
        runs a handful of instructions per solve rather than one per bound."""
        a_mx, lba_mx, uba_mx, g_mx = self._data(f)(*args)
        _, lbx, ubx = self._bounds(f)
        z = f.conic(h=f.hessian, g=g_mx, a=a_mx, lba=lba_mx, uba=uba_mx,
                    lbx=ca.DM(lbx), ubx=ca.DM(ubx))["x"]
        return Answer(*self._check(f)(z, a_mx, uba_mx))

    def _data(self, f: Formulation) -> ca.Function:
        """Parameters -> (A, lba, uba, the linear cost g): the rows, and the fallback's pull
        towards the target, min |u - u_ref|^2."""
        q, _, _ = self._bounds(f)
        g: ca.SX = ca.SX(ca.DM(q))
        if not f.form.has_clfs:
            g = -2.0 * self.params.input_weight * reference_velocity(
                self.steered(self.symbols), self.symbols[1], self.symbols[2], self.robots,
                self.params)
        a, lba, uba = f.data(*self.symbols)
        return ca.Function("swarm_qp_rows", self.symbols, [a, lba, uba, g])

    def _check(self, f: Formulation) -> ca.Function:
        """(z, A, uba) -> the fields of `Answer`."""
        p, robots = self.params, self.robots
        z = ca.SX.sym("z", f.z.velocities.stop + len(f.z.slacks))
        a = ca.SX.sym("a", f.data.sparsity_out(0))
        uba = ca.SX.sym("uba", f.rows.count)
        _, lbx, ubx = self._bounds(f)
        violation = _violation(f.rows, z, a, uba, lbx, ubx)
        u = z[f.z.velocities]
        peak_speed2 = ca.mmax(ca.sum1(ca.reshape(u, 2, robots) ** 2))
        slack = {name: z[col] for name, col in f.z.slack.items()}
        delta2 = slack.get("delta2", ca.SX(p.barrier_rate))  # else the fixed rate
        if "delta1" not in slack:  # the fallback: no CLF, no certificate
            fields = (u, ca.SX(math.nan), delta2, violation, peak_speed2, ca.SX(math.inf))
        else:
            fields = (u, slack["delta1"], delta2, violation, peak_speed2, slack["delta1"])
        return ca.Function("swarm_qp_check", [z, a, uba], list(fields))


def _violation(rows: Rows, z: ca.SX, a: ca.SX, uba: ca.SX, lbx: list[float],
               ubx: list[float]) -> ca.SX:
    """The largest constraint violation of `z`, each scaled by 1 + |bound|. Entries and
    bounds that are constants of the rows (the speed polygon's) enter as constants, so that
    casadi folds them: the check costs less than the rows."""
    values: list[Any] = a.nonzeros()
    # `a` holds the nonzeros of rows.matrix() in column-major order, one per entry
    entries = sorted(rows.entries, key=lambda e: (e[1], e[0]))
    if len(entries) == len(values):
        values = [v if isinstance(v, float) else values[k]
                  for k, (_, _, v) in enumerate(entries)]
    az = ca.mtimes(ca.SX(a.sparsity(), ca.vertcat(*values)), z)
    bound = [u if isinstance(u, float) else uba[k] for k, u in enumerate(rows.upper)]
    # every row is either  A z <= uba  (lba = -inf) or  A z >= 0  (uba = +inf); only the
    # finite sides enter the check (inf / inf would be nan, and mmax skips nan)
    checks = [(az[k] - bound[k]) / (1.0 + ca.fabs(bound[k])) for k in rows.upper_rows()]
    checks += [-az[k] for k in rows.lower_rows()]
    for k, (lo, hi) in enumerate(zip(lbx, ubx, strict=True)):
        if math.isfinite(lo):
            checks.append((lo - z[k]) / (1.0 + abs(lo)))
        if math.isfinite(hi):
            checks.append((z[k] - hi) / (1.0 + abs(hi)))
    return ca.mmax(ca.vertcat(*checks))


class QpInputs:
    """The QP's parameters in one flat buffer, which every compiled formulation reads without
    a copy, and a named view of it per parameter (in `QpBuilder.names` order); slots no step
    fills stay inactive."""

    def __init__(self, builder: QpBuilder, copies: int = 0) -> None:
        """copies: 0 for one QP, else the number of per-robot QPs (one row of the buffer,
        a column of the mapped Function's input, each)."""
        self.buffer = np.zeros((copies, sum(builder.sizes)) if copies else sum(builder.sizes))
        ends = np.cumsum(builder.sizes)
        views = {name: self.buffer[..., end - size:end]
                 for name, size, end in zip(builder.names, builder.sizes, ends, strict=True)}
        self.x, self.waypoint, self.offsets = views["x"], views["w"], views["offsets"]
        self.box, self.halfplanes, self.ellipses = (views["box"], views["halfplanes"],
                                                    views["ellipses"])
        self.pair_select = views.get("pair_select")
        self.lead = views.get("lead")
        self.previous = views.get("previous")
        self.neighbours = views.get("neighbours")
        self.box[:] = NO_BOX
        for row in np.atleast_2d(self.halfplanes):
            fill_slots(row, None, 3, INACTIVE_HALFPLANE)
        for row in np.atleast_2d(self.ellipses):
            fill_slots(row, None, 6, INACTIVE_ELLIPSE)


# --- solving: one call per control step ------------------------------------------------------

class _Compiled:
    """One formulation's flat Function bound to the shared input buffer and its own output
    vector (`OutputLayout`), through casadi's zero-copy buffer."""

    def __init__(self, function: ca.Function, inputs: QpInputs, layout: OutputLayout,
                 solver: str, status: bool = True) -> None:
        self.function = function
        copies = inputs.buffer.shape[:-1]  # () for one QP, (r,) per robot
        self.out = np.zeros((*copies, layout.size))
        self.velocities = self.out[..., layout.velocities]
        self._inputs = inputs
        self._solver = solver
        # daqp is a dual active-set method: each iterate is dual feasible, so an answer that
        # satisfies every row and bound (the check `_attempt` makes) is optimal within that
        # tolerance whatever the status says; reading the status (the stats dict) would cost
        # more than the solve itself at r = 3. The other solvers' answers need their status,
        # unless `status` is False: a mapped Function's stats are those of one robot's QP,
        # so each per-robot answer is judged by the check alone.
        self._needs_status = status and solver != "daqp"
        self.renew()

    def renew(self) -> None:
        """(Re)allocate solver memory; one warm-up call absorbs qpOASES' banner."""
        buf, ev = self.function.buffer()
        # casadi's stub asks for the byte size, which its SWIG wrapper takes from the buffer
        buf.set_arg(0, memoryview(self._inputs.buffer))  # type: ignore[call-arg, arg-type]
        buf.set_res(0, memoryview(self.out))  # type: ignore[call-arg, arg-type]
        self._buf, self._eval = buf, ev
        if self._solver == "qpoases":
            saved = self._inputs.buffer.copy()
            x = self._inputs.x
            x[...] = np.arange(x.size).reshape(x.shape) * 10.0  # 10 m apart: harmless
            with _quiet_stdout():
                ev()
            self._inputs.buffer[:] = saved

    def run(self) -> str | None:
        """Evaluate at the current inputs; None on success, else the solver's status."""
        self.out.fill(math.nan)  # an aborted evaluation leaves nan, never stale data
        self._eval()
        if self._buf.ret() != 0:
            return "solver: failed"
        if self._needs_status:
            stats = self._buf.stats()
            if not stats.get("success", False):
                return f"solver: {stats.get('return_status', 'failed')}"
        return None


class FormationQp:
    """The refinement QP for one swarm, built once (`QpBuilder`); ``solve`` is called every
    control step.

    ``params.clf`` picks the formulation ("split" or "paper", see docs/refinement.md); when
    it fails, the safety fallback (speed and barrier rows only, pulled towards the target)
    is solved instead, and only when that fails too the robots stop.

    Attributes: params, function (the casadi Function (x, w, offsets, box, halfplanes,
    ellipses[, pair_select]) -> (u, delta1, delta2, violation) of the chosen formulation),
    flat_function (the same with one flat input and output), data_function, constraint_count,
    calls, fallbacks, failures (stops).
    """

    def __init__(self, params: QpParams) -> None:
        params.validate()
        self.params = params
        self.per_robot = params.per_robot and params.robots > 1
        if self.per_robot:
            self._builder = QpBuilder(robot_params(params), params.neighbours)
            self._inputs = QpInputs(self._builder, params.robots)
        else:
            self._builder = QpBuilder(params)
            self._inputs = QpInputs(self._builder)
        self._outputs = OutputLayout.for_robots(self._builder.robots)
        self._pairs = np.triu_indices(params.robots, 1)
        formulations = [self._builder.formulation(form) for form in stages(params)]
        self._stages = [self._compile(f) for f in formulations]
        main = formulations[0]
        self.function = self._builder.named_function(main)
        self.flat_function = self._stages[0].function
        self.data_function = main.data
        self.constraint_count = main.rows.count
        self._safety: _Compiled | None = None
        self.calls = 0
        self.fallbacks = 0
        self.failures = 0

    def _compile(self, f: Formulation) -> _Compiled:
        flat = self._builder.flat_function(f)
        if self.per_robot:  # one call solves every robot's QP, one column each
            flat = flat.map(self.params.robots)
        return _Compiled(flat, self._inputs, self._outputs, self.params.solver,
                         status=not self.per_robot)

    def fallback(self) -> _Compiled:
        """The safety fallback, compiled the first time it is needed (about as long as the QP
        itself took to build; the default rows need it only on numerical trouble)."""
        if self._safety is None:
            self._safety = self._compile(self._builder.formulation(SafetyForm(self.params)))
        return self._safety

    def solve(self, positions: np.ndarray, waypoint: Sequence[float], offsets: np.ndarray,
              free_box: Sequence[float] | None = None,
              halfplanes: Sequence[Sequence[float]] | None = None,
              ellipses: Sequence[Sequence[float]] | None = None,
              lead: np.ndarray | None = None,
              previous: np.ndarray | None = None) -> QpResult:
        """One control step.  positions, offsets: (r, 2); waypoint: (x, y); free_box:
        (xmin, ymin, xmax, ymax) for robot centres or None; halfplanes: up to params.halfplanes
        rows (nx, ny, b); ellipses: up to params.ellipses rows (ex, ey, p11, p12, p22, side);
        lead: (r, 2), with a velocity lag the lead points x + tau v the CLFs steer (None: the
        positions); previous: (r, 2), with max_accel the last command (None: at rest).
        Never raises; when neither the QP nor its fallback can be solved, u = 0 (ok False)."""
        self.calls += 1
        if self.per_robot:
            return self._solve_robots(positions, waypoint, offsets, free_box, halfplanes,
                                      ellipses, lead, previous)
        try:
            problem = self._load(positions, waypoint, offsets, free_box, halfplanes, ellipses)
            if problem is None:
                problem = self._load_model(positions, lead, previous)
            if problem is not None:
                return self._fail(problem, math.nan)
            for stage in self._stages:  # split: delta1 <= 0 first, then delta1 free
                status = self._attempt(stage)
                if status is None:
                    return self._result(stage, fallback=False)
            safety = self.fallback()
            fallback = self._attempt(safety)
            if fallback is None:
                self.fallbacks += 1
                return self._result(safety, fallback=True, status=f"fallback: {status}")
        except Exception as exc:  # noqa: BLE001 - the controller must never crash here
            return self._fail(f"error: {type(exc).__name__}: {exc}", math.nan)
        return self._fail(f"{status}; fallback {fallback}",
                          float(safety.out[self._outputs.violation]))

    def _solve_robots(self, positions: np.ndarray, waypoint: Sequence[float],
                      offsets: np.ndarray, free_box: Sequence[float] | None,
                      halfplanes: Sequence[Sequence[float]] | None,
                      ellipses: Sequence[Sequence[float]] | None, lead: np.ndarray | None,
                      previous: np.ndarray | None) -> QpResult:
        """`solve` with one QP per robot: every stage solves all robots in one call, and
        each robot keeps the first stage whose answer passes the check (its barrier rows,
        halves of the pairs' rows, hold in every stage, so any mix is safe)."""
        try:
            problem = self._load_robots(positions, waypoint, offsets, free_box, halfplanes,
                                        ellipses, lead, previous)
            if problem is not None:
                return self._fail(problem, math.nan)
            answer = np.full_like(self._stages[0].out, math.nan)
            pending = np.ones(self.params.robots, dtype=bool)
            fallback = False
            for stage in [*self._stages, None]:
                if stage is None:  # the safety fallback, for the robots still pending
                    stage, fallback = self.fallback(), True
                if stage.run() is None:
                    good = pending & self._valid_rows(stage.out)
                    answer[good] = stage.out[good]
                    pending &= ~good
                if not pending.any():
                    break
        except Exception as exc:  # noqa: BLE001 - the controller must never crash here
            return self._fail(f"error: {type(exc).__name__}: {exc}", math.nan)
        at = self._outputs
        if pending.any():
            return self._fail(f"solver: no valid answer for {int(pending.sum())} robots",
                              math.nan)
        if fallback:
            self.fallbacks += 1
        u = _onto_disc(answer[:, at.velocities].copy(), self.params.max_speed)
        delta1 = math.nan if fallback else float(answer[:, at.delta1].max())
        certified = not fallback and float(answer[:, at.premise].max()) <= self.params.tolerance
        return QpResult(u, delta1, float(answer[:, at.delta2].max()), True,
                        "fallback: a robot's QP failed" if fallback else "ok",
                        float(answer[:, at.violation].max()), certified, fallback)

    def _valid_rows(self, out: np.ndarray) -> np.ndarray:
        """Per robot: its answer is finite and satisfies its rows within tolerance."""
        at = self._outputs
        violation = out[:, at.violation]
        with np.errstate(invalid="ignore"):
            valid: np.ndarray = (np.isfinite(out[:, at.velocities]).all(axis=1)
                                 & np.isfinite(violation) & (violation <= self.params.tolerance))
        return valid

    def _load_robots(self, positions: np.ndarray, waypoint: Sequence[float],
                     offsets: np.ndarray, free_box: Sequence[float] | None,
                     halfplanes: Sequence[Sequence[float]] | None,
                     ellipses: Sequence[Sequence[float]] | None, lead: np.ndarray | None,
                     previous: np.ndarray | None) -> str | None:
        """The per-robot QPs' inputs, one row each: robot i steers to its own place in the
        formation, w + f_i - mean(f); a reason not to solve, or None."""
        inputs, r = self._inputs, self.params.robots
        x = np.asarray(positions, dtype=float).reshape(r, 2)
        f = np.asarray(offsets, dtype=float).reshape(r, 2)
        wx, wy = waypoint
        inputs.x[...] = x
        inputs.waypoint[...] = f - f.sum(axis=0) / r + (wx, wy)
        inputs.box[...] = NO_BOX if free_box is None else (*free_box, 1.0)
        for rows, target, width, inactive in ((halfplanes, inputs.halfplanes, 3,
                                               INACTIVE_HALFPLANE),
                                              (ellipses, inputs.ellipses, 6, INACTIVE_ELLIPSE)):
            if target.size or rows:
                fill_slots(target[0], rows, width, inactive)
                target[1:] = target[0]
        problem = self._load_model(x, lead, previous)
        if problem is not None:
            return problem
        if not math.isfinite(inputs.buffer.sum()):
            return "non-finite input"
        return self._select_neighbours(x)

    def _select_neighbours(self, x: np.ndarray) -> str | None:
        """Per robot, every other robot within collision_radius into one of its slots; a
        reason not to solve when some robot has more of them than slots (a dropped close
        neighbour could collide)."""
        slots, nb = self.params.neighbours, self._inputs.neighbours
        assert nb is not None
        d2 = np.sum((x[:, None, :] - x[None, :, :]) ** 2, axis=2)
        np.fill_diagonal(d2, math.inf)
        close = d2 <= self.params.collision_radius ** 2
        most = int(close.sum(axis=1).max())
        if most > slots:
            return f"neighbour slots exhausted: {most} robots within local_radius, {slots} slots"
        k = min(slots, len(x) - 1)
        nearest = np.argsort(d2, axis=1, kind="stable")[:, :k]  # (r, k), the closest first
        on = np.take_along_axis(close, nearest, axis=1)
        view = nb.reshape(len(x), slots, 3)
        view[:] = 0.0
        view[:, :k, :2] = x[nearest] * on[..., None]
        view[:, :k, 2] = on
        return None

    # -- filling the parameters ----------------------------------------------------------
    def _load(self, positions: np.ndarray, waypoint: Sequence[float], offsets: np.ndarray,
              free_box: Sequence[float] | None, halfplanes: Sequence[Sequence[float]] | None,
              ellipses: Sequence[Sequence[float]] | None) -> str | None:
        """Write the inputs into the shared buffer; a reason not to solve, or None."""
        inputs = self._inputs
        inputs.x[:] = np.asarray(positions, dtype=float).reshape(inputs.x.shape)
        wx, wy = waypoint  # exactly two numbers (a numpy view would broadcast one)
        inputs.waypoint[0], inputs.waypoint[1] = wx, wy
        inputs.offsets[:] = np.asarray(offsets, dtype=float).reshape(inputs.offsets.shape)
        if free_box is None:
            inputs.box[:] = NO_BOX
        else:
            inputs.box[:4] = free_box
            inputs.box[4] = 1.0
        if inputs.halfplanes.size or halfplanes:
            fill_slots(inputs.halfplanes, halfplanes, 3, INACTIVE_HALFPLANE)
        if inputs.ellipses.size or ellipses:
            fill_slots(inputs.ellipses, ellipses, 6, INACTIVE_ELLIPSE)
        if not math.isfinite(inputs.buffer.sum()):
            return "non-finite input"
        if inputs.pair_select is not None:
            slots = self._builder.slots
            needed = self._select_pairs(inputs.x.reshape(-1, 2), inputs.pair_select)
            if needed > slots:
                return f"local pairs exhausted: {needed} pairs within local_radius, " \
                       f"{slots} slots"
        return None

    def _load_model(self, positions: np.ndarray, lead: np.ndarray | None,
                    previous: np.ndarray | None) -> str | None:
        """The robot model's inputs (the central QP's flat views, or the per-robot QPs' one
        row per robot): the lead points (None: the positions) and the last command (None:
        at rest); a reason not to solve, or None."""
        inputs = self._inputs
        if inputs.lead is not None:
            inputs.lead[...] = np.asarray(positions if lead is None else lead,
                                          dtype=float).reshape(inputs.lead.shape)
            if not np.isfinite(inputs.lead).all():
                return "non-finite input"
        if inputs.previous is not None:
            inputs.previous[...] = 0.0 if previous is None else \
                np.asarray(previous, dtype=float).reshape(inputs.previous.shape)
            if not np.isfinite(inputs.previous).all():
                return "non-finite input"
        return None

    def _select_pairs(self, x: np.ndarray, select: np.ndarray) -> int:
        """Local mode: put every pair closer than collision_radius into a collision slot.

        Returns the number of such pairs; when it exceeds the slot count nothing is written
        and the caller reports a failure (a dropped close pair could collide)."""
        i, j = self._pairs
        d2 = np.sum((x[i] - x[j]) ** 2, axis=1)
        close = np.flatnonzero(d2 <= self.params.collision_radius ** 2)
        if close.size > self._builder.slots:
            return int(close.size)
        select[:] = 0.0
        base = np.arange(close.size) * self.params.robots
        select[base + i[close]] = 1.0
        select[base + j[close]] = -1.0
        return int(close.size)

    # -- solving and reading the outputs --------------------------------------------------
    def _attempt(self, qp: _Compiled) -> str | None:
        """Solve one formulation; None when its answer is valid, else why not."""
        status = qp.run()
        if status is not None:
            if self.params.solver == "qpoases":
                qp.renew()  # a failed hot start can poison the next one
            return status
        violation = float(qp.out[self._outputs.violation])
        # the velocities are bounded when valid: their sum is finite exactly when they are
        if not math.isfinite(violation) or not math.isfinite(qp.velocities.sum()):
            return "solver: non-finite solution"
        if violation > self.params.tolerance:
            return f"solver: constraint violation {violation:.2e}"
        return None

    def _result(self, qp: _Compiled, *, fallback: bool, status: str = "ok") -> QpResult:
        out, at = qp.out, self._outputs
        u = qp.velocities.reshape(-1, 2).copy()
        vmax = self.params.max_speed
        if out[at.peak_speed2] > vmax * vmax:  # tiny polygon/rounding excess: onto the disc
            u = _onto_disc(u, vmax)
        delta1, delta2, violation, _, premise = out[at.delta1:].tolist()
        certified = not fallback and premise <= self.params.tolerance  # delta1 <= 0
        return QpResult(u, delta1, delta2, True, status, violation, certified, fallback)

    def _fail(self, status: str, violation: float) -> QpResult:
        self.failures += 1
        return QpResult(np.zeros((self.params.robots, 2)), math.nan, math.nan, False, status,
                        violation)


def _onto_disc(u: np.ndarray, vmax: float) -> np.ndarray:
    """`u` (r, 2) with every row longer than vmax scaled back onto the disc (in place)."""
    norm2 = u[:, 0] ** 2 + u[:, 1] ** 2
    over = norm2 > vmax * vmax
    u[over] *= (vmax * (1.0 - 1e-12) / np.sqrt(norm2[over]))[:, None]
    return u


def robot_params(params: QpParams) -> QpParams:
    """The parameters of one robot's QP in the per-robot decomposition: one robot, whose CLF
    (the "centroid" CLF of a one-robot swarm) steers it to its place in the formation. Within
    min(d_G, d_F / 2) of its place every robot is, the centroid is within d_G of the waypoint
    and every pair within d_F of the formation: `reached` holds."""
    return replace(params, robots=1, pairs="all", decomposition="central",
                   goal_tolerance=min(params.goal_tolerance, 0.5 * params.formation_tolerance))
