"""The parameters of the refinement QP, each declared once.

Every field of `QpParams` carries a `Param` in its metadata: the block of a `.swarm` file it is
written in ("swarm", "control", or None for options only the Python API sets), its unit, its
range and what it means. The resolver takes the keys, defaults and ranges of the language from
here, `QpParams.validate` checks the same ranges, and the docs and the language server show the
same meaning and unit: a new setting is one new field.

Self-contained (standard library only): embedded verbatim in every generated controller module.
"""

import math
from dataclasses import dataclass, field, fields
from typing import Any

QP_SOLVERS = ("daqp", "qpoases", "proxqp")
"""Conic solvers that FormationQp accepts (all bundled with the casadi wheel)."""

DEFAULT_QP_SOLVER = "daqp"
"""Default conic solver; chosen by measurement, see docs/refinement.md."""

PER_ROBOT_FROM = 25
"""Swarms of this many robots and more solve the QP per robot by default (`decomposition`
"auto"): the central QP's step time grows with r^3 and misses 10 ms at r = 100, see
docs/refinement.md; smaller swarms, the paper's case among them, keep the central QP."""

CLF_FORMS = ("split", "paper")
"""How the QP writes its CLF and barrier rows: "split" (the default, see docs/refinement.md)
or "paper" (eq. swarm_qp as printed: one delta1 for every CLF, one delta2 for every CBF)."""


@dataclass(frozen=True)
class Param:
    """How one QP parameter is written, what it means and which values it takes."""

    block: str | None
    """"swarm" or "control": the block of a .swarm file that sets it; None: Python API only."""
    meaning: str
    unit: str = ""
    kind: str = "number"
    """"number", "integer", "name" (one of `choices`) or "optional" (a number or None)."""
    minimum: float | None = None
    exclusive: bool = False
    """The minimum itself is out of range."""
    maximum: float | None = None
    choices: tuple[str, ...] = ()

    def range_text(self) -> str:
        """The valid values in words, e.g. '> 0' or 'one of daqp, qpoases, proxqp'."""
        if self.choices:
            return "one of " + ", ".join(self.choices)
        parts = []
        if self.minimum is not None:
            parts.append(f"{'>' if self.exclusive else '>='} {_number(self.minimum)}")
        if self.maximum is not None:
            parts.append(f"<= {_number(self.maximum)}")
        return " and ".join(parts) or "any number"

    def problem(self, value: object) -> str | None:
        """Why `value` is not valid for this parameter, or None."""
        if self.kind == "optional" and value is None:
            return None
        if self.kind == "name":
            return None if value in self.choices else f"must be {self.range_text()}"
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return "must be a number"
        # ints are whole and finite, however large (float() of 10**400 would overflow)
        if self.kind == "integer" and isinstance(value, float) and not value.is_integer():
            return "must be a whole number"
        if isinstance(value, float) and not math.isfinite(value):
            return "must be finite"
        low = self.minimum is not None and (value <= self.minimum if self.exclusive
                                            else value < self.minimum)
        high = self.maximum is not None and value > self.maximum
        return f"must be {self.range_text()}" if low or high else None


def _number(x: float) -> str:
    """A bound for messages: 1,000,000 rather than 1e+06, 0.01 as it is."""
    return f"{int(x):,}" if float(x).is_integer() else f"{x:g}"


def _param(default: Any, block: str | None, meaning: str, **spec: Any) -> Any:
    return field(default=default, metadata={"param": Param(block, meaning, **spec)})


_POSITIVE = {"minimum": 0.0, "exclusive": True}
# The maxima keep every number a mission may give within what the QP's floating point and
# the abstraction's geometry handle (docs/language.md lists them; lint enforces them, E404).
_LENGTH = {**_POSITIVE, "maximum": 1000.0}
_WEIGHT = {**_POSITIVE, "maximum": 1.0e6}


@dataclass(frozen=True)
class QpParams:
    """Parameters of the refinement QP (see each field's `Param` for its meaning and range)."""

    robots: int = field(metadata={"param": Param(
        "swarm", "number of robots r", kind="integer", minimum=1, maximum=100)})
    radius: float = _param(0.05, "swarm", "body radius of one robot", unit="m", **_LENGTH)
    separation: float = _param(0.3, "swarm", "d_O: minimum distance between robot centres",
                               unit="m", **_LENGTH)
    max_speed: float = _param(5.0, "swarm", "u_max: top speed of every robot", unit="m/s",
                              **_POSITIVE, maximum=1000.0)
    control_period: float = _param(0.01, "swarm", "the period at which the controller is "
                                   "called (it caps the barrier rate at 1/period)", unit="s",
                                   **_POSITIVE, maximum=1.0)
    velocity_lag: float = _param(0.0, "swarm", "first-order time constant of velocity "
                                 "tracking (0: the robots take the commanded velocity at once)",
                                 unit="s", minimum=0.0, maximum=10.0)
    position_noise: float = _param(0.0, "swarm", "bound on the error of every measured "
                                   "position (the barriers keep this much more room)", unit="m",
                                   minimum=0.0, maximum=1.0)
    max_accel: float | None = _param(None, "swarm", "acceleration bound of every robot (none: "
                                     "unbounded); commands change by at most max_accel x "
                                     "control_period a step", unit="m/s^2", kind="optional",
                                     **_POSITIVE, maximum=1.0e4)
    settle_time: float = _param(4.0, "control", "T_ud: fixed-time bound on reaching the next "
                                "abstract state", unit="s", minimum=0.1, maximum=3600.0)
    mu: float = _param(1.5, "control", "fixed-time CLF exponent parameter (> 1)",
                       minimum=1.0, exclusive=True, maximum=100.0)
    goal_tolerance: float = _param(0.15, "control", "d_G: how close the centroid must come to "
                                   "the cell centre", unit="m", **_LENGTH)
    formation_tolerance: float = _param(0.05, "control", "d_F: how close every relative "
                                        "displacement must come to the formation's", unit="m",
                                        **_LENGTH)
    slack_weight: float = _param(10.0, "control", "w_delta1: linear cost on the CLF slack "
                                 "delta1 (pushes it below zero)", minimum=0.0, maximum=1.0e6)
    polygon_sides: int = _param(16, "control", "sides of the polygon inscribed in the speed "
                                "disc", kind="integer", minimum=3, maximum=256)
    max_barrier_rate: float = _param(20.0, "control", "upper bound on the barrier slack "
                                     "delta2", unit="1/s", **_POSITIVE, maximum=1.0e4)
    solver: str = _param(DEFAULT_QP_SOLVER, "control", "conic solver of the QP", kind="name",
                         choices=QP_SOLVERS)
    clf: str = _param("split", None, '"split": CLF rows inside their set decoupled from '
                      "delta1, barriers at max_barrier_rate, solved with delta1 <= 0 first "
                      '(docs/refinement.md); "paper": eq. swarm_qp as printed',
                      kind="name", choices=CLF_FORMS)
    inside_rate: float = _param(5.0, None, '"split": rate k of the CLF rows already inside '
                                "their set (dh <= -k h keeps them inside)", unit="1/s",
                                **_POSITIVE)
    assignment: str = _param("optimal", None, 'robots to slots at each new target: "optimal" '
                             "(least total squared distance, docs/semantics.md) or "
                             '"fixed" (robot i always takes slot i, as in the paper)',
                             kind="name", choices=("optimal", "fixed"))
    pairs: str = _param("all", None, '"all" (every pair i<j) or "local" (see '
                        "docs/refinement.md)", kind="name", choices=("all", "local"))
    local_radius: float | None = _param(None, None, '"local" mode: pairs closer than this get '
                                        "a collision CBF; None: separation + 2 max_speed "
                                        "0.02 (control steps <= 20 ms)", unit="m",
                                        kind="optional", **_LENGTH)
    local_pairs: int | None = _param(None, None, '"local" mode: collision CBF slots; None: '
                                     "3 r (a solve with more close pairs fails)",
                                     kind="optional", minimum=1, maximum=5000)
    decomposition: str = _param("auto", None, '"central": one QP for the swarm (the paper\'s); '
                                '"per_robot": one small QP per robot with its neighbours, '
                                'solved in one call (docs/refinement.md); "auto": per_robot '
                                "from PER_ROBOT_FROM robots on", kind="name",
                                choices=("auto", "central", "per_robot"))
    neighbours: int = _param(12, None, '"per_robot": collision slots of each robot (a solve '
                             "with more neighbours within local_radius fails)",
                             kind="integer", minimum=1, maximum=99)
    halfplanes: int = _param(0, None, "extra half-plane slots applied to every robot",
                             kind="integer", minimum=0, maximum=64)
    ellipses: int = _param(0, None, "ellipse slots applied to every robot", kind="integer",
                           minimum=0, maximum=64)
    input_weight: float = _param(1.0, None, "H entry of every velocity component",
                                 **_WEIGHT)
    delta1_weight: float = _param(1.0, None, "H entry of delta1", **_WEIGHT)
    delta2_weight: float = _param(0.01, None, "H entry of delta2", **_WEIGHT)
    tolerance: float = _param(1.0e-6, None, "feasibility tolerance used to accept a solution "
                              "(scaled by 1 + |bound|)", **_POSITIVE, maximum=0.01)

    def validate(self) -> None:
        """Raise ValueError naming the first parameter out of its range."""
        for f in fields(self):
            spec: Param = f.metadata["param"]
            value = getattr(self, f.name)
            problem = spec.problem(value)
            if problem is not None:
                raise ValueError(f"{f.name} {problem}; got {value!r}")

    @property
    def clf_gain(self) -> float:
        """a1 = a2 = mu pi / (2 T_ud)."""
        return self.mu * math.pi / (2.0 * self.settle_time)

    @property
    def clf_exponents(self) -> tuple[float, float]:
        """(g1, g2) = (1 + 1/mu, 1 - 1/mu)."""
        return 1.0 + 1.0 / self.mu, 1.0 - 1.0 / self.mu

    @property
    def speed_apothem(self) -> float:
        """The speed every robot has in every direction: u_max cos(pi / polygon_sides)."""
        return self.max_speed * math.cos(math.pi / self.polygon_sides)

    @property
    def barrier_rate(self) -> float:
        """gamma, the barrier rows' rate: max_barrier_rate, capped at 1 / control_period (above
        it a held command can cross a barrier between two calls) and, with a velocity lag
        tau, at 1 / (4 tau) (above it the lagged approach to a barrier overshoots);
        docs/refinement.md, "The declared robot model"."""
        caps = [self.max_barrier_rate, 1.0 / self.control_period]
        if self.velocity_lag > 0:
            caps.append(1.0 / (4.0 * self.velocity_lag))
        return min(caps)

    @property
    def arrival_tolerances(self) -> tuple[float, float]:
        """(d_G, d_F) as the controller judges arrival on measured positions: each shrunk by
        what the noise bound e can hide (the centroid is off by at most e, a pair by at most
        2 e), so an arrival it measures is one the true positions make; without noise, the
        mission's tolerances."""
        e = self.position_noise
        return self.goal_tolerance - e, self.formation_tolerance - 2.0 * e

    @property
    def lag_gain(self) -> float:
        """1 - exp(-period / tau): how far one period moves the velocity towards the command
        (1 without lag)."""
        if self.velocity_lag <= 0:
            return 1.0
        return -math.expm1(-self.control_period / self.velocity_lag)

    @property
    def per_robot(self) -> bool:
        """The QP is solved per robot (`decomposition`, "auto" by the swarm's size)."""
        if self.decomposition == "auto":
            return self.robots >= PER_ROBOT_FROM
        return self.decomposition == "per_robot"

    @property
    def collision_radius(self) -> float:
        """Distance beyond which a pair is dropped from the collision CBF in "local" mode."""
        if self.local_radius is not None:
            return self.local_radius
        return self.separation + 2.0 * self.max_speed * max(self.control_period, 0.02)


def param_specs(block: str | None = None) -> dict[str, Param]:
    """Name -> `Param` of every QP parameter, or of those written in `block`."""
    return {f.name: f.metadata["param"] for f in fields(QpParams)
            if block is None or f.metadata["param"].block == block}


def mission_params(params: QpParams) -> dict[str, object]:
    """The parameters a mission file sets (its `swarm` and `control` keys), in field order."""
    return {name: getattr(params, name) for name, spec in param_specs().items()
            if spec.block is not None}
