"""The rows of the refinement QP (Sec. III-C, eq. swarm_qp), one family at a time.

`Rows` builds the constraint matrix over ``z = [u_1, ..., u_r, slacks]`` as casadi ``SX``
expressions of the QP's parameters; each family (speed polygon, centroid and formation CLFs,
collision and free-space CBFs) adds its rows through a formulation (`Form`), which says how
one CLF row and one barrier row are written:

* `PaperForm`: as printed, every CLF ``dh u <= delta1 h - a1 max(0, h)^g1 - a2 max(0, h)^g2``
  sharing delta1, every barrier ``dh u >= -delta2 h`` sharing delta2 in [0, max_barrier_rate];
* `SplitForm` (the default): delta1 relaxes only the CLFs outside their set, a CLF inside
  its set reads ``dh u <= -inside_rate h``, a barrier ``dh u >= -max_barrier_rate max(h, 0)``
  (qp.py solves it with delta1 <= 0 first, the certificate, and with delta1 free only where
  that has no solution);
* `SafetyForm` (the fallback): the speed and barrier rows alone.

docs/refinement.md explains each. Self-contained (standard library, numpy, casadi and
params.py): embedded verbatim in every generated controller module, before qp.py.
"""

import math
from collections.abc import Sequence
from dataclasses import dataclass

import casadi as ca

from swarmspec.controller.params import QpParams

Entry = ca.SX | float
Terms = list[tuple[int, Entry]]


@dataclass(frozen=True)
class Decision:
    """The QP's decision vector ``z = [u_1, ..., u_r, slacks]``: robot i's velocity in columns
    2i and 2i + 1, then one column per slack of the formulation (`Form.slacks`, in order)."""

    robots: int
    slacks: tuple[str, ...]

    @property
    def velocities(self) -> slice:
        return slice(0, 2 * self.robots)

    @property
    def slack(self) -> dict[str, int]:
        """Slack name -> its column."""
        return {name: 2 * self.robots + k for k, name in enumerate(self.slacks)}

    def per_column(self, velocity: float, slack: dict[str, float]) -> list[float]:
        """One value per column of z (a cost, a bound, the Hessian's diagonal): `velocity` for
        every velocity entry, `slack[name]` for each slack."""
        return [velocity] * (2 * self.robots) + [slack[name] for name in self.slacks]


class Rows:
    """The constraint matrix A of the QP, built one row at a time; it owns the row counter.

    Every row is either ``A z <= upper`` (lower = -inf) or ``A z >= 0`` (upper = +inf), over
    the decision vector `z` (`Decision`)."""

    def __init__(self, z: Decision) -> None:
        self.slack = z.slack
        self.columns = 2 * z.robots + len(z.slacks)
        self.entries: list[tuple[int, int, Entry]] = []
        self.lower: list[Entry] = []
        self.upper: list[Entry] = []

    @property
    def count(self) -> int:
        return len(self.lower)

    def at_most(self, terms: Sequence[tuple[int, Entry]], bound: Entry) -> None:
        self._add(terms, -ca.inf, bound)

    def at_least_zero(self, terms: Sequence[tuple[int, Entry]]) -> None:
        self._add(terms, 0.0, ca.inf)

    def _add(self, terms: Sequence[tuple[int, Entry]], lower: Entry, upper: Entry) -> None:
        row = self.count
        self.entries += [(row, col, val) for col, val in terms]
        self.lower.append(lower)
        self.upper.append(upper)

    def matrix(self) -> ca.SX:
        rows, cols, vals = zip(*self.entries, strict=True)
        return ca.SX.triplet(list(rows), list(cols), ca.vertcat(*vals), self.count,
                             self.columns)

    def upper_rows(self) -> list[int]:
        """Rows with a finite upper bound (the CLF and speed rows)."""
        return [k for k, u in enumerate(self.upper) if not (isinstance(u, float) and u == ca.inf)]

    def lower_rows(self) -> list[int]:
        """Rows ``A z >= 0`` (the barrier rows)."""
        upper = set(self.upper_rows())
        return [k for k in range(self.count) if k not in upper]


def robot_terms(i: int, gx: Entry, gy: Entry) -> Terms:
    """Terms (gx, gy) on robot i's velocity."""
    return [(2 * i, gx), (2 * i + 1, gy)]


def pair_terms(i: int, j: int, gx: Entry, gy: Entry) -> Terms:
    """Terms (gx, gy) on u_i and (-gx, -gy) on u_j: the derivative along x_ij = x_i - x_j."""
    return robot_terms(i, gx, gy) + robot_terms(j, -gx, -gy)


def clf_rhs(h: ca.SX, p: QpParams) -> ca.SX:
    """-a1 max(0, h)^g1 - a2 max(0, h)^g2 (fixed-time convergence, a1 = a2)."""
    a = p.clf_gain
    g1, g2 = p.clf_exponents
    hp = ca.fmax(0, h)
    return -a * hp ** g1 - a * hp ** g2


class Form:
    """How one formulation writes a CLF row ``dh u <= ...`` and a barrier row ``dh u >= ...``
    (`terms` is dh u); subclasses are the QP's three formulations."""

    slacks: tuple[str, ...] = ()
    has_clfs = True

    def __init__(self, p: QpParams) -> None:
        self.p = p

    def clf(self, rows: Rows, terms: Terms, h: ca.SX) -> None:
        raise NotImplementedError

    def barrier(self, rows: Rows, terms: Terms, h: ca.SX, push: Entry = 0.0) -> None:
        """dh u >= -gamma max(h, 0) + push: the loosest rate the delta2 bound allows, and no
        demand to recover where h < 0 (u = 0 satisfies it unless `push`, the noise term of a
        pair, is positive)."""
        rows.at_most([(col, -val) for col, val in terms],
                     self.p.barrier_rate * ca.fmax(h, 0) - push)


class PaperForm(Form):
    """Eq. swarm_qp as printed: every CLF shares delta1, every CBF shares delta2."""

    slacks = ("delta1", "delta2")

    def clf(self, rows: Rows, terms: Terms, h: ca.SX) -> None:
        rows.at_most([*terms, (rows.slack["delta1"], -h)], clf_rhs(h, self.p))

    def barrier(self, rows: Rows, terms: Terms, h: ca.SX, push: Entry = 0.0) -> None:
        if isinstance(push, float) and push == 0.0:
            rows.at_least_zero([*terms, (rows.slack["delta2"], h)])
        else:
            rows.at_most([(col, -val) for col, val in terms] + [(rows.slack["delta2"], -h)],
                         -push)


class SplitForm(Form):
    """delta1 relaxes only the CLFs outside their set; a CLF inside its set reads
    dh u <= -inside_rate h (it stays inside) and never constrains delta1. `certified`: the
    QP with delta1 <= 0 (the fixed-time certificate), else with delta1 free."""

    slacks = ("delta1",)

    def __init__(self, p: QpParams, certified: bool = True) -> None:
        super().__init__(p)
        self.certified = certified

    def clf(self, rows: Rows, terms: Terms, h: ca.SX) -> None:
        outside = ca.fmax(h, 0)
        rows.at_most([*terms, (rows.slack["delta1"], -outside)],
                      clf_rhs(h, self.p) + self.p.inside_rate * ca.fmax(-h, 0))


class SafetyForm(Form):
    """The fallback: speed and barrier rows only (no CLF); the cost pulls towards the target."""

    has_clfs = False

    def clf(self, rows: Rows, terms: Terms, h: ca.SX) -> None:
        return None


def stages(p: QpParams) -> list[Form]:
    """The formulations `FormationQp.solve` tries in turn before the safety fallback."""
    if p.clf == "paper":
        return [PaperForm(p)]
    return [SplitForm(p, certified=True), SplitForm(p, certified=False)]


def speed_polygon(rows: Rows, r: int, p: QpParams) -> None:
    """cos(t_k) u_x + sin(t_k) u_y <= u_max cos(pi/n): the inscribed regular polygon."""
    n_sides = p.polygon_sides
    for i in range(r):
        for k in range(n_sides):
            t = 2.0 * math.pi * k / n_sides
            rows.at_most(robot_terms(i, math.cos(t), math.sin(t)), p.speed_apothem)


def accel_rows(rows: Rows, r: int, previous: ca.SX, p: QpParams) -> None:
    """|u - previous| <= max_accel control_period per component: the command changes no
    faster than the robots can follow."""
    assert p.max_accel is not None
    step = p.max_accel * p.control_period
    for i in range(r):
        for k in (0, 1):
            rows.at_most([(2 * i + k, 1.0)], previous[2 * i + k] + step)
            rows.at_most([(2 * i + k, -1.0)], step - previous[2 * i + k])


def centroid_clf(rows: Rows, form: Form, x: ca.SX, w: ca.SX, r: int, d_g: float) -> None:
    """The centroid CLF, h_W = |x_c - w|^2 - d_G^2."""
    xc = ca.vertcat(ca.sum1(x[0::2]), ca.sum1(x[1::2])) / r
    ew = xc - w
    hw = ca.sumsqr(ew) - d_g ** 2
    form.clf(rows, [t for i in range(r) for t in robot_terms(i, 2.0 * ew[0] / r, 2.0 * ew[1] / r)],
             hw)


def formation_clfs(rows: Rows, form: Form, x: ca.SX, off: ca.SX,
                    pairs: Sequence[tuple[int, int]], d_f: float) -> None:
    """One formation CLF per pair, h_F = |x_ij - f_ij|^2 - d_F^2."""
    for i, j in pairs:
        e = x[2 * i:2 * i + 2] - x[2 * j:2 * j + 2] - (off[2 * i:2 * i + 2]
                                                       - off[2 * j:2 * j + 2])
        form.clf(rows, pair_terms(i, j, 2.0 * e[0], 2.0 * e[1]), ca.sumsqr(e) - d_f ** 2)


def pair_barrier(dx: ca.SX, separation: Entry, p: QpParams) -> tuple[ca.SX, Entry]:
    """h_D of a pair measured `dx` apart, and its noise term: with every position off by at
    most e = position_noise, h_D = max(|dx| - 2e, 0)^2 - d_O^2 is at most the true pair's, and
    push = 4 e (2 max_speed) covers the error of the gradient 2 dx (docs/refinement.md,
    "The declared robot model"); without noise, |dx|^2 - d_O^2 and 0."""
    noise = p.position_noise
    if noise <= 0:
        return ca.sumsqr(dx) - separation, 0.0
    gap = ca.fmax(ca.norm_2(dx) - 2.0 * noise, 0.0)
    return gap ** 2 - separation, 8.0 * noise * p.max_speed


def collision_cbfs(rows: Rows, form: Form, x: ca.SX, r: int) -> None:
    """One collision CBF per pair, h_D = |x_ij|^2 - d_O^2."""
    for i in range(r):
        for j in range(i + 1, r):
            dx = x[2 * i:2 * i + 2] - x[2 * j:2 * j + 2]
            h, push = pair_barrier(dx, form.p.separation ** 2, form.p)
            form.barrier(rows, pair_terms(i, j, 2.0 * dx[0], 2.0 * dx[1]), h, push)


def collision_cbfs_local(rows: Rows, form: Form, x: ca.SX, sel: ca.SX, slots: int,
                          r: int) -> None:
    """The collision CBFs of the pairs the caller selects (`sel`: +1 at i, -1 at j per slot);
    an empty slot reads 0 u >= 0."""
    xs = ca.reshape(x, 2, r)  # column i = robot i
    for k in range(slots):
        s = sel[k * r:(k + 1) * r]
        dx = ca.mtimes(xs, s)
        terms = [t for i in range(r)
                 for t in robot_terms(i, 2.0 * dx[0] * s[i], 2.0 * dx[1] * s[i])]
        # an empty slot (s = 0) reads 0 u >= -gamma max(h, 0) with h = 0 - 0: never binding
        h, push = pair_barrier(dx, form.p.separation ** 2 * ca.sumsqr(s) / 2.0, form.p)
        form.barrier(rows, terms, h, push * ca.sumsqr(s) / 2.0)


def neighbour_cbfs(rows: Rows, form: Form, x: ca.SX, nb: ca.SX, slots: int) -> None:
    """The per-robot QP's half of each collision CBF (`nb`: per slot a neighbour's position
    and 1, or 0 0 0 when empty): 2 (2 dx u_i) >= -gamma max(h, 0) + push, so that robot i's
    and robot j's rows add up to the pair's row of `collision_cbfs`; an empty slot reads
    0 u >= -gamma max(h, 0)."""
    for k in range(slots):
        on = nb[3 * k + 2]
        dx = x[0:2] - nb[3 * k:3 * k + 2]
        h, push = pair_barrier(dx, form.p.separation ** 2, form.p)
        # an empty slot's h is 1: its row never binds, not even the paper's delta2 h >= 0
        form.barrier(rows, robot_terms(0, 4.0 * dx[0] * on, 4.0 * dx[1] * on),
                     on * h + (1.0 - on), push * on)


def free_space_cbfs(rows: Rows, form: Form, x: ca.SX, box: ca.SX, hp: ca.SX, el: ca.SX,
                     r: int) -> None:
    """Per robot: the box walls, then the extra half-planes, then the ellipses."""
    p = form.p
    # a linear barrier's gradient is exact under noise: moving it in by the noise bound
    # makes the measured h a lower bound of the true one
    noise = p.position_noise
    for i in range(r):
        xi = x[2 * i:2 * i + 2]
        on = box[4]  # 1: box active, 0: rows read 0 u + 1 (h = 1) and never constrain
        for k, sign in ((0, 1.0), (1, 1.0), (0, -1.0), (1, -1.0)):
            bound = box[k] if sign > 0 else box[k + 2]
            form.barrier(rows, [(2 * i + k, sign * on)],
                         on * (sign * (xi[k] - bound) - noise) + (1.0 - on))
        for k in range(p.halfplanes):
            nx, ny, b = hp[3 * k], hp[3 * k + 1], hp[3 * k + 2]
            form.barrier(rows, robot_terms(i, nx, ny),
                         nx * xi[0] + ny * xi[1] - b - noise * ca.hypot(nx, ny))
        for k in range(p.ellipses):
            eta = el[6 * k:6 * k + 2]
            pm = ca.vertcat(ca.horzcat(el[6 * k + 2], el[6 * k + 3]),
                            ca.horzcat(el[6 * k + 3], el[6 * k + 4]))
            side = el[6 * k + 5]
            d = xi - eta
            pd = ca.mtimes(pm, d)
            form.barrier(rows, robot_terms(i, 2.0 * side * pd[0], 2.0 * side * pd[1]),
                         side * (ca.dot(d, pd) - 1.0))


def reference_velocity(x: ca.SX, w: ca.SX, off: ca.SX, r: int, p: QpParams) -> ca.SX:
    """The fallback's reference velocity: each robot straight to its target position
    w + offset_i with gain 2 a (a = mu pi / (2 T_ud)), capped at the polygon's apothem."""
    gain = 2.0 * p.clf_gain
    parts = []
    for i in range(r):
        e = w + off[2 * i:2 * i + 2] - x[2 * i:2 * i + 2]
        parts.append(gain * e / ca.fmax(1.0, gain * ca.norm_2(e) / p.speed_apothem))
    return ca.vertcat(*parts)
