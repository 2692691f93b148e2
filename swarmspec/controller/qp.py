"""Control refinement QP of Sec. III-C (eq. swarm_qp): CBF and fixed-time-CLF formation control.

Self-contained: imports only the standard library, numpy and casadi (and the controller
files pasted before it), so that its text can be pasted verbatim into a generated standalone
controller module.

For ``r`` single-integrator robots ``x_i' = u_i`` in the plane the decision vector is
``z = [u_1, ..., u_r, slacks]`` and the QP is

    min  z^T H z + Q^T z
    s.t. u_i in the regular polygon inscribed in the disc of radius max_speed,
         one fixed-time CLF row for the centroid (h_W = |x_c - w|^2 - d_G^2) and one per
         formation pair (h_F = |x_ij - f_ij|^2 - d_F^2), a = mu pi / (2 T_ud),
         one CBF row per robot pair (h_D = |x_ij|^2 - d_O^2) and per free-space barrier h_O
         (a box, optional half-planes and ellipses),

with the CLF and CBF rows written by the formulation ``params.clf`` picks (rows.py): the
paper's, sharing delta1 and delta2, or the default "split" rows. ``FormationQp.solve`` never
raises: when the QP fails it solves the safety fallback (speed and barrier rows, pulled
towards the target), and only when that fails too it returns the stop command ``u = 0``
with ``ok = False``. Both are built once as ``casadi.Function``s around ``casadi.conic``;
every solve is one call through casadi's zero-copy buffer interface.
"""

import contextlib
import math
import os
import sys
from collections.abc import Iterator, Sequence
from typing import Any, NamedTuple

import casadi as ca
import numpy as np

from swarmspec.controller.params import QpParams
from swarmspec.controller.rows import (
    Form,
    Rows,
    SafetyForm,
    SplitForm,
    centroid_clf,
    collision_cbfs,
    collision_cbfs_local,
    formation_clfs,
    free_space_cbfs,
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
    if np.linalg.norm(x.mean(axis=0) - w) > goal_tolerance:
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


class _Compiled:
    """One formulation compiled to a flat casadi Function (one input vector, one output
    vector [u, delta1, delta2, violation, max |u_i|^2, delta1 or inf]) and its zero-copy
    buffer."""

    def __init__(self, function: ca.Function, inputs: np.ndarray, nu: int, solver: str) -> None:
        self.function = function
        self.out = np.zeros(nu + 5)
        self._in = inputs
        self._nu = nu
        self._solver = solver
        self.renew()

    def renew(self) -> None:
        """(Re)allocate solver memory; one warm-up call absorbs qpOASES' banner."""
        buf, ev = self.function.buffer()
        # casadi's stub asks for the byte size, which its SWIG wrapper takes from the buffer
        buf.set_arg(0, memoryview(self._in))  # type: ignore[call-arg, arg-type]
        buf.set_res(0, memoryview(self.out))  # type: ignore[call-arg, arg-type]
        self._buf, self._eval = buf, ev
        if self._solver == "qpoases":
            saved = self._in.copy()
            self._in[:self._nu] = np.arange(self._nu) * 10.0  # x first: a harmless problem
            with _quiet_stdout():
                ev()
            self._in[:] = saved

    def run(self) -> str | None:
        """Evaluate at the current inputs; None on success, else the solver's status."""
        self.out.fill(math.nan)  # an aborted evaluation leaves nan, never stale data
        self._eval()
        stats = self._buf.stats()
        if self._buf.ret() != 0 or not stats.get("success", False):
            return f"solver: {stats.get('return_status', 'failed')}"
        return None


class FormationQp:
    """The refinement QP for one swarm, built once; ``solve`` is called every control step.

    ``params.clf`` picks the formulation ("split" or "paper", see docs/refinement.md); when
    it fails, the safety fallback (speed and barrier rows only, pulled towards the target)
    is solved instead, and only when that fails too the robots stop.

    Attributes: params, function (the casadi Function (x, w, offsets, box, halfplanes,
    ellipses[, pair_select]) -> (u, delta1, delta2, violation) of the chosen formulation),
    calls, fallbacks, failures (stops).
    """

    def __init__(self, params: QpParams) -> None:
        params.validate()
        self.params = params
        r = params.robots
        self._r = r
        self._form_pairs = formation_pairs(r, params.pairs)
        self._local = params.pairs == "local" and r > 1
        all_pairs = [(i, j) for i in range(r) for j in range(i + 1, r)]
        if self._local:
            slots = params.local_pairs if params.local_pairs is not None else 3 * r
            self._slots = min(slots, len(all_pairs))
        else:
            self._slots = len(all_pairs)
        self._iu, self._ju = np.triu_indices(r, 1)
        symbols, names = self._symbols()
        self._sizes = [s.numel() for s in symbols]
        self._in = np.zeros(sum(self._sizes))
        views, start = [], 0
        for size in self._sizes:
            views.append(self._in[start:start + size])
            start += size
        self._x, self._w, self._f, self._box, self._hp, self._el = views[:6]
        self._sel = views[6] if self._local else None
        self._box[:] = NO_BOX
        self._fill_slots(self._hp, None, 3, INACTIVE_HALFPLANE)
        self._fill_slots(self._el, None, 6, INACTIVE_ELLIPSE)
        forms = stages(params)
        self._stages = [self._compile(form, symbols, names, main=k == 0)
                        for k, form in enumerate(forms)]
        self._symbols_names = (symbols, names)
        self._safety: _Compiled | None = None
        self.calls = 0
        self.fallbacks = 0
        self.failures = 0

    # -- construction -------------------------------------------------------------------
    def _symbols(self) -> tuple[list[ca.SX], list[str]]:
        """The QP's parameters: state, waypoint, offsets, box, slots (and pair selection)."""
        p, nu = self.params, 2 * self._r
        symbols = [ca.SX.sym("x", nu), ca.SX.sym("w", 2), ca.SX.sym("offsets", nu),
                   ca.SX.sym("box", 5), ca.SX.sym("halfplanes", 3 * p.halfplanes),
                   ca.SX.sym("ellipses", 6 * p.ellipses)]
        names = ["x", "w", "offsets", "box", "halfplanes", "ellipses"]
        if self._local:
            symbols.append(ca.SX.sym("pair_select", self._slots * self._r))
            names.append("pair_select")
        return symbols, names

    def _rows(self, form: Form, symbols: list[ca.SX]) -> Rows:
        r = self._r
        x, w, off, box, hp, el = symbols[:6]
        rows = Rows(2 * r, form.slacks)
        speed_polygon(rows, r, self.params)
        if form.has_clfs:
            centroid_clf(rows, form, x, w, r)
            formation_clfs(rows, form, x, off, self._form_pairs,
                            self.params.formation_tolerance / (2.0 if self._local else 1.0))
        if self._local:
            collision_cbfs_local(rows, form, x, symbols[6], self._slots, r)
        else:
            collision_cbfs(rows, form, x, r)
        free_space_cbfs(rows, form, x, box, hp, el, r)
        return rows

    def _compile(self, form: Form, symbols: list[ca.SX], names: list[str],
                 main: bool = False) -> _Compiled:
        p = self.params
        rows = self._rows(form, symbols)
        amat = rows.matrix()
        data = ca.Function("swarm_qp_data", symbols, [amat, ca.vertcat(*rows.lower),
                                                      ca.vertcat(*rows.upper)])
        with _quiet_stdout():
            conic = ca.conic(f"swarm_qp{type(form).__name__.lower()}", p.solver,
                             {"h": self._hessian(form).sparsity(), "a": amat.sparsity()},
                             _solver_options(p.solver))
        # the same QP with one flat input and one flat output, for the zero-copy buffer call
        flat_in = ca.MX.sym("p", sum(self._sizes))
        parts = ca.vertsplit(flat_in, [int(v) for v in np.cumsum([0, *self._sizes])])
        flat = ca.Function("swarm_qp_flat", [flat_in], [ca.vertcat(*self._solution(
            form, conic, data, rows, parts))])
        if main:
            self.data_function = data
            self.constraint_count = rows.count
            mx_in = [ca.MX.sym(n, s.sparsity()) for n, s in zip(names, symbols, strict=True)]
            self.function = ca.Function(
                "swarm_qp", mx_in, list(self._solution(form, conic, data, rows, mx_in)[:4]),
                names, ["u", "delta1", "delta2", "violation"])
            self.flat_function = flat
        return _Compiled(flat, self._in, 2 * self._r, p.solver)

    def _hessian(self, form: Form) -> ca.DM:
        """H of the cost (conic minimises 1/2 z'Hz; the paper writes z'Hz)."""
        p, nu = self.params, 2 * self._r
        slack = {"delta1": p.delta1_weight, "delta2": p.delta2_weight}
        hdiag = [2.0 * p.input_weight] * nu + [2.0 * slack[s] for s in form.slacks]
        return ca.DM(ca.Sparsity.diag(len(hdiag)), hdiag)

    def _bounds(self, form: Form) -> tuple[list[float], list[float], list[float]]:
        """Linear cost and variable bounds of the slacks (after the 2r velocity entries)."""
        p, inf = self.params, ca.inf
        certified = isinstance(form, SplitForm) and form.certified
        table = {"delta1": (p.slack_weight, -inf, 0.0 if certified else inf),
                 "delta2": (0.0, 0.0, p.max_barrier_rate)}
        nu = 2 * self._r
        q = [0.0] * nu + [table[s][0] for s in form.slacks]
        lbx = [-p.max_speed] * nu + [table[s][1] for s in form.slacks]
        ubx = [p.max_speed] * nu + [table[s][2] for s in form.slacks]
        return q, lbx, ubx

    def _solution(self, form: Form, conic: ca.Function, data: ca.Function, rows: Rows,
                  args: list[ca.MX]) -> tuple[ca.MX, ...]:
        """(u, delta1, delta2, violation, max |u_i|^2, delta1 or inf) at `args`, as MX."""
        p, nu = self.params, 2 * self._r
        q, lbx, ubx = self._bounds(form)
        g: ca.MX = ca.MX(ca.DM(q))
        if not form.has_clfs:  # min |u - u_ref|^2
            g = -2.0 * p.input_weight * reference_velocity(args[0], args[1], args[2], self._r, p)
        a_mx, lba_mx, uba_mx = data(*args)
        z = conic(h=self._hessian(form), g=g, a=a_mx, lba=lba_mx, uba=uba_mx,
                  lbx=ca.DM(lbx), ubx=ca.DM(ubx))["x"]
        az = ca.mtimes(a_mx, z)
        # every row is either  A z <= uba  (lba = -inf) or  A z >= 0  (uba = +inf); only the
        # finite sides enter the check (inf / inf would be nan, and mmax skips nan)
        upper, lower = rows.upper_rows(), rows.lower_rows()
        checks = [(az[upper] - uba_mx[upper]) / (1.0 + ca.fabs(uba_mx[upper]))]
        if lower:
            checks.append(-az[lower])
        for k, (lo, hi) in enumerate(zip(lbx, ubx, strict=True)):
            if math.isfinite(lo):
                checks.append((lo - z[k]) / (1.0 + abs(lo)))
            if math.isfinite(hi):
                checks.append((z[k] - hi) / (1.0 + abs(hi)))
        viol = ca.mmax(ca.vertcat(*checks))
        umax2 = ca.mmax(ca.sum1(ca.reshape(z[:nu], 2, self._r) ** 2))
        slack = {name: z[col] for name, col in rows.slack.items()}
        delta2 = slack.get("delta2", ca.MX(p.max_barrier_rate))  # else the fixed rate
        if "delta1" not in slack:  # the fallback: no CLF, no certificate
            return z[:nu], ca.MX(math.nan), delta2, viol, umax2, ca.MX(math.inf)
        return z[:nu], slack["delta1"], delta2, viol, umax2, slack["delta1"]

    # -- solving ------------------------------------------------------------------------
    def _select_pairs(self, x: np.ndarray) -> int:
        """Local mode: put every pair closer than collision_radius into a collision slot.

        Returns the number of such pairs; when it exceeds the slot count nothing is written
        and the caller reports a failure (a dropped close pair could collide)."""
        r = self._r
        d2 = np.sum((x[self._iu] - x[self._ju]) ** 2, axis=1)
        idx = np.flatnonzero(d2 <= self.params.collision_radius ** 2)
        if idx.size > self._slots:
            return int(idx.size)
        sel = self._sel
        assert sel is not None
        sel[:] = 0.0
        base = np.arange(idx.size) * r
        sel[base + self._iu[idx]] = 1.0
        sel[base + self._ju[idx]] = -1.0
        return int(idx.size)

    def _load(self, positions: np.ndarray, waypoint: Sequence[float], offsets: np.ndarray,
              free_box: Sequence[float] | None, halfplanes: Sequence[Sequence[float]] | None,
              ellipses: Sequence[Sequence[float]] | None) -> str | None:
        """Write the inputs into the shared buffer; a reason not to solve, or None."""
        self._x[:] = np.asarray(positions, dtype=float).reshape(self._x.shape)
        self._w[:] = np.asarray(waypoint, dtype=float).reshape(2)
        self._f[:] = np.asarray(offsets, dtype=float).reshape(self._f.shape)
        if free_box is None:
            self._box[:] = NO_BOX
        else:
            self._box[:4] = np.asarray(free_box, dtype=float).reshape(4)
            self._box[4] = 1.0
        if self._hp.size or halfplanes:
            self._fill_slots(self._hp, halfplanes, 3, INACTIVE_HALFPLANE)
        if self._el.size or ellipses:
            self._fill_slots(self._el, ellipses, 6, INACTIVE_ELLIPSE)
        if not math.isfinite(float(self._in.sum())):
            return "non-finite input"
        if self._local:
            needed = self._select_pairs(self._x.reshape(-1, 2))
            if needed > self._slots:
                return f"local pairs exhausted: {needed} pairs within local_radius, " \
                       f"{self._slots} slots"
        return None

    def solve(self, positions: np.ndarray, waypoint: Sequence[float], offsets: np.ndarray,
              free_box: Sequence[float] | None = None,
              halfplanes: Sequence[Sequence[float]] | None = None,
              ellipses: Sequence[Sequence[float]] | None = None) -> QpResult:
        """One control step.  positions, offsets: (r, 2); waypoint: (x, y); free_box:
        (xmin, ymin, xmax, ymax) for robot centres or None; halfplanes: up to params.halfplanes
        rows (nx, ny, b); ellipses: up to params.ellipses rows (ex, ey, p11, p12, p22, side).
        Never raises; when neither the QP nor its fallback can be solved, u = 0 (ok False)."""
        self.calls += 1
        try:
            problem = self._load(positions, waypoint, offsets, free_box, halfplanes, ellipses)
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
        return self._fail(f"{status}; fallback {fallback}", float(safety.out[-3]))

    def fallback(self) -> _Compiled:
        """The safety fallback, compiled the first time it is needed (about as long as the QP
        itself took to build; the default rows need it only on numerical trouble)."""
        if self._safety is None:
            self._safety = self._compile(SafetyForm(self.params), *self._symbols_names)
        return self._safety

    def _attempt(self, qp: _Compiled) -> str | None:
        """Solve one formulation; None when its answer is valid, else why not."""
        status = qp.run()
        if status is not None:
            if self.params.solver == "qpoases":
                qp.renew()  # a failed hot start can poison the next one
            return status
        out = qp.out
        if not np.isfinite(out[:-5]).all() or not math.isfinite(out[-3]):
            return "solver: non-finite solution"
        if out[-3] > self.params.tolerance:
            return f"solver: constraint violation {out[-3]:.2e}"
        return None

    def _result(self, qp: _Compiled, *, fallback: bool, status: str = "ok") -> QpResult:
        n = 2 * self._r
        d1, d2, violation, umax2, premise = (float(v) for v in qp.out[n:])
        u = qp.out[:n].reshape(-1, 2).copy()
        vmax = self.params.max_speed
        if umax2 > vmax * vmax:  # tiny polygon/rounding excess: scale those rows onto the disc
            norm2 = u[:, 0] ** 2 + u[:, 1] ** 2
            over = norm2 > vmax * vmax
            u[over] *= (vmax * (1.0 - 1e-12) / np.sqrt(norm2[over]))[:, None]
        certified = not fallback and premise <= self.params.tolerance  # delta1 <= 0
        return QpResult(u, d1, d2, True, status, violation, certified, fallback)

    @staticmethod
    def _fill_slots(target: np.ndarray, rows: Sequence[Sequence[float]] | None, width: int,
                    inactive: tuple[float, ...]) -> None:
        slots = target.size // width
        given = 0 if rows is None else len(rows)
        if given > slots:
            raise ValueError(f"{given} slots given, QP has {slots}")
        if given:
            target[:given * width] = np.asarray(rows, dtype=float).reshape(-1)
        for k in range(given, slots):
            target[k * width:(k + 1) * width] = inactive

    def _fail(self, status: str, violation: float) -> QpResult:
        self.failures += 1
        return QpResult(np.zeros((self._r, 2)), math.nan, math.nan, False, status, violation)
