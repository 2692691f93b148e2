"""The `swarm` and `control` blocks -> `QpParams`.

The keys, their defaults and their ranges are not written here: each is declared once,
as the metadata of a `QpParams` field (swarmspec/controller/params.py), and read off it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

from swarmspec.controller.params import Param, QpParams, param_specs
from swarmspec.diagnostics import Note, Span, error, warning
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.context import Context, did_you_mean

DYNAMICS = Param("swarm", "the robots' motion model", kind="name",
                 choices=("single_integrator",))
"""The one language-only key: the QP is written for single integrators."""

SWARM_PARAMS = {**param_specs("swarm"), "dynamics": DYNAMICS}
CONTROL_PARAMS = param_specs("control")
DEFAULTS = QpParams(robots=1)


@dataclass(frozen=True)
class Parameters:
    """What the swarm and control blocks say."""

    params: QpParams | None
    """None if the swarm block is missing or does not say how many robots."""
    swarm_span: Span | None
    entry_spans: Mapping[tuple[str, str], Span]
    """(block, key) -> the line setting it, for every key given once and known."""

    def span_of(self, block: str, key: str) -> Span | None:
        return self.entry_spans.get((block, key))

    def param_spans(self) -> tuple[tuple[str, Span], ...]:
        """(key, line) of every key the file sets, in file order."""
        return tuple((key, span) for (_, key), span in self.entry_spans.items())


def parameters(ctx: Context) -> Parameters:
    """The swarm and control blocks as QP parameters, defaults filled in."""
    spans: dict[tuple[str, str], Span] = {}
    swarm, swarm_span = _block(ctx, "swarm", SWARM_PARAMS, spans)
    control, _ = _block(ctx, "control", CONTROL_PARAMS, spans)
    if swarm_span is None:
        if ctx.broke("swarm"):
            return Parameters(None, None, spans)
        ctx.report(error("E101", "the mission has no 'swarm' block", Span.point(ctx.file, 1, 1),
                         suggestion="add a block 'swarm' ... 'end' with at least 'robots N'"))
        return Parameters(None, None, spans)
    if "robots" not in swarm:
        if ("swarm", "robots") not in spans and not ctx.broke("robots"):
            # else its value was wrong (or its line broken), and said so
            ctx.report(error("E101", "the swarm block does not say how many robots",
                             swarm_span, suggestion="add a line 'robots N'"))
        return Parameters(None, swarm_span, spans)
    swarm.pop("dynamics", None)
    params = replace(DEFAULTS, **swarm, **control)
    if params.separation < 2 * params.radius:
        where = spans.get(("swarm", "separation")) or spans.get(("swarm", "radius")) or swarm_span
        ctx.report(warning("W401", f"separation {params.separation:g} m is less than two robot "
                                   f"radii ({2 * params.radius:g} m): robots may touch",
                           where, suggestion="separation is the minimum distance between "
                                             "robot centres: make it at least 2 x radius"))
    _check_robot_model(ctx, params, spans, swarm_span)
    return Parameters(params, swarm_span, spans)


def _check_robot_model(ctx: Context, p: QpParams, spans: Mapping[tuple[str, str], Span],
                       swarm_span: Span) -> None:
    """Warnings on robot-model settings the controller cannot honour as written: each says
    what the controller does instead, with the numbers, and the fix."""
    def where(*keys: tuple[str, str]) -> Span:
        return next((spans[k] for k in keys if k in spans), swarm_span)

    if p.barrier_rate < p.max_barrier_rate:
        period_cap = 1.0 / p.control_period
        if p.barrier_rate < period_cap:
            cause = (f"1 / (4 velocity_lag) = {_g(p.barrier_rate)} 1/s (faster, the lagged "
                     "approach to a barrier overshoots it)")
        else:
            cause = (f"1 / control_period = {_g(period_cap)} 1/s (faster, a command held for "
                     "one period can cross a barrier between two calls)")
        ctx.report(warning(
            "W404", f"max_barrier_rate {_g(p.max_barrier_rate)} 1/s is above {cause}: the "
                    f"barriers run at {_g(p.barrier_rate)} 1/s",
            where(("control", "max_barrier_rate"), ("swarm", "velocity_lag"),
                  ("swarm", "control_period")),
            suggestion=f"set max_barrier_rate {_g(p.barrier_rate)} (or lower) to say so"))
    settle = 3.0 * p.velocity_lag
    if p.settle_time < settle:
        ctx.report(warning(
            "W405", f"settle_time {_g(p.settle_time)} s is below 3 x velocity_lag = "
                    f"{_g(settle)} s: the robots take that long to follow a change of command "
                    "to within 5 %, so no move can settle in time",
            where(("control", "settle_time"), ("swarm", "velocity_lag")),
            suggestion=f"set settle_time >= {_g(settle)}, or declare the lag the robots have"))
    for key in ("goal_tolerance", "formation_tolerance"):
        tolerance = getattr(p, key)
        if p.position_noise > 0 and 2.0 * p.position_noise >= tolerance:
            ctx.report(warning(
                "W406", f"position_noise {_g(p.position_noise)} m is at least half of {key} "
                        f"{_g(tolerance)} m: the controller judges arrival on measured "
                        "positions with the tolerances less what the noise can hide "
                        "(goal_tolerance - noise, formation_tolerance - 2 noise), which leaves "
                        f"{key} no room",
                where(("swarm", "position_noise"), ("control", key)),
                suggestion=f"make {key} more than {_g(2.0 * p.position_noise)} m"))
    if p.max_accel is not None and p.max_speed / p.max_accel > p.settle_time:
        ctx.report(warning(
            "W407", f"with max_accel {_g(p.max_accel)} m/s^2 the robots need "
                    f"{_g(p.max_speed / p.max_accel)} s to reach max_speed "
                    f"{_g(p.max_speed)} m/s, longer than settle_time {_g(p.settle_time)} s",
            where(("swarm", "max_accel"), ("control", "settle_time")),
            suggestion="raise settle_time, or lower max_speed to what the robots reach"))


def _g(x: float) -> str:
    return f"{x:.3g}"


def _block(ctx: Context, kind: str, params: dict[str, Param],
           spans: dict[tuple[str, str], Span]) -> tuple[dict[str, Any], Span | None]:
    """The values a `swarm` or `control` block sets, and the block's span; records in `spans`
    where each key is set."""
    stmts = [s for s in ctx.statements(sx.BlockStmt) if s.kind == kind]
    for extra in stmts[1:]:
        ctx.report(error("E102", f"second {kind} block", extra.span,
                         notes=[Note(f"the first {kind} block is here", stmts[0].span)],
                         suggestion="merge the two blocks"))
    values: dict[str, Any] = {}
    seen: dict[str, Span] = {}
    for entry in stmts[0].entries if stmts else ():
        key = entry.key.text
        if key not in params:
            ctx.report(error("E103", f"unknown {kind} key '{key}'", entry.key.span,
                             suggestion=did_you_mean(key, params) or
                             f"the {kind} keys are: {', '.join(params)}"))
            continue
        if key in seen:
            ctx.report(error("E104", f"'{key}' is given twice", entry.key.span,
                             notes=[Note("first given here", seen[key])]))
            continue
        seen[key] = entry.key.span
        spans[(kind, key)] = entry.span
        value = _value(ctx, key, params[key], entry)
        if value is not None:
            values[key] = value
    return values, stmts[0].span if stmts else None


def _value(ctx: Context, key: str, param: Param, entry: sx.BlockEntry) -> float | str | None:
    """The value of one entry, or None (with an error) if it is not one `param` takes."""
    value = entry.value
    if param.kind == "name":
        if not isinstance(value, sx.Name) or value.text not in param.choices:
            shown = value.text
            ctx.report(error("E105", f"'{key}' must be {param.range_text()}, not '{shown}'",
                             value.span, suggestion=did_you_mean(shown, param.choices)))
            return None
        return value.text
    if not isinstance(value, sx.Number):
        ctx.report(error("E105", f"'{key}' takes a number, not '{value.text}'", value.span))
        return None
    number = ctx.number(value, f"'{key}'", integer=param.kind == "integer")
    if number is None:
        return None
    if param.problem(number) is not None:
        ctx.report(error("E404", f"'{key}' must be {param.range_text()}, not {value.text}",
                         value.span))
        return None
    return int(number) if param.kind == "integer" else number
