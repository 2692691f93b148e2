"""How much time a move needs: the closed-form bound of the fixed-time certificate, and the
settle_time or max_speed a dropped move would have needed (found with the controller's code).

The certificate. The centroid CLF row with delta1 <= 0 reads, for the distance D to the
waypoint and h = D^2 - d_G^2,

    2 D |u_c| >= a (h^g1 + h^g2),   a = mu pi / (2 T_ud),

and the centroid moves at most at the speed every robot has in every direction, the speed
polygon's apothem u = u_max cos(pi / n). Along a straight move it must hold at every
distance the swarm passes, so the certificate needs

    T_ud >= mu pi max_{d_G < D' <= D} (h'^g1 + h'^g2) / (4 D' u).

(The right-hand side grows with D for the default mu, but not for every mu; the maximum
is taken over a fine grid of D'.) Below it the QP still steers (delta1 > 0, at full speed),
without the guarantee; the feasibility stage then measures the move instead.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np

from swarmspec.controller.params import QpParams, param_specs
from swarmspec.limits import MAX_FIX_SEARCH_SECONDS, MAX_SEARCHED_SETTLE_TIME
from swarmspec.mission import Mission

if TYPE_CHECKING:  # `lint` needs the closed-form bound only, not the QP (nor casadi)
    from swarmspec.abstraction.moves import Start
    from swarmspec.controller.program import State

GRID = 512
"""Distances at which the certificate bound is evaluated along a move."""
BISECTIONS = 10



def certificate_time(params: QpParams, distance: float, speed: float | None = None) -> float:
    """The smallest settle_time for which the centroid row keeps delta1 <= 0 along a straight
    move of `distance` metres at `speed` (default: the polygon's apothem); 0 within d_G."""
    d_g = params.goal_tolerance
    if distance <= d_g:
        return 0.0
    u = params.speed_apothem if speed is None else speed
    g1, g2 = params.clf_exponents
    d = np.linspace(d_g, distance, GRID)[1:]
    h = d * d - d_g * d_g
    return float(params.mu * math.pi * np.max((h ** g1 + h ** g2) / d) / (4.0 * u))


def one_cell_move(params: QpParams, cell_size: float) -> float:
    """The longest distance a one-cell move starts from: the next centre is a cell away and
    the swarm may have arrived goal_tolerance short of this one."""
    return cell_size + params.goal_tolerance


class SearchStopped(Exception):  # noqa: N818 (it is not an error: the budget ran out)
    """A fix search ran past its deadline (`limits.MAX_FIX_SEARCH_SECONDS`)."""


def deadline() -> float:
    """The end of a fix search that starts now (`time.monotonic` seconds)."""
    return time.monotonic() + MAX_FIX_SEARCH_SECONDS


def _arrives(mission: Mission, a: State, b: State, starts: list[Start],
             until: float | None = None, **change: Any) -> bool:
    """Does a -> b, from every start in `starts` that lies inside its own box, arrive within
    settle_time with the parameters changed as given? A start that fails moves to the front
    of `starts`, so the next question asks it first. SearchStopped past `until`."""
    from swarmspec.abstraction.moves import MoveChecker

    changed = replace(mission, params=replace(mission.params, **change))
    checker = MoveChecker(changed)
    for k, start in enumerate(starts):
        if until is not None and time.monotonic() > until:
            raise SearchStopped
        outcome = checker.outcome(a, b, start, None)
        if outcome is not None and not outcome.ok(checker.limit):
            starts.insert(0, starts.pop(k))
            return False
    return True


IDEAL_MODEL = {"velocity_lag": 0.0, "max_accel": None, "control_period": 0.01}
"""The robot model of the paper (a single integrator that takes its command at once)."""


def model_cause(mission: Mission, a: State, b: State, starts: list[Start]) -> str | None:
    """When the declared robot model is what makes a -> b too slow (the ideal robots of
    the paper arrive in time from every start), the model's keys in words, e.g.
    "velocity_lag 0.2 s"; else None."""
    p = mission.params
    declared = [(key, getattr(p, key)) for key, ideal in IDEAL_MODEL.items()
                if getattr(p, key) != ideal and not (key == "control_period"
                                                     and p.control_period <= 0.02)]
    if not declared or not _arrives(mission, a, b, starts, **dict(IDEAL_MODEL)):
        return None
    units = {"velocity_lag": "s", "control_period": "s", "max_accel": "m/s^2"}
    return " and ".join(f"{key} {value:g} {units[key]}" for key, value in declared)


def needed(mission: Mission, a: State, b: State, starts: list[Start], key: str,
           until: float | None = None) -> float | None:
    """The smallest settle_time (key "settle_time") or max_speed ("max_speed") with which the
    move a -> b arrives in time from every one of `starts` (the stage's worst starts: so the
    value found is one the stage accepts the move with, not only from the start that failed
    first), by bisection between the mission's value and one at which the certificate holds
    all the way, capped at the parameter's maximum (and a settle_time at
    MAX_SEARCHED_SETTLE_TIME); None if even that is not enough, inf if not even the searched
    settle_time is. SearchStopped when the search runs past `until`."""
    p = mission.params
    starts = list(starts)
    distance = max(float(np.linalg.norm(np.asarray(start.offset)
                                        + np.subtract(mission.grid.center(a[0]),
                                                      mission.grid.center(b[0]))))
                   for start in starts)
    low = float(getattr(p, key))
    maximum = param_specs()[key].maximum
    if key == "settle_time":
        # the lead point arrives in the certificate's time; the robots follow it with the lag
        # (and reach speed at max_accel)
        follow = 5.0 * p.velocity_lag + (p.max_speed / p.max_accel if p.max_accel else 0.0)
        high = max(2.0 * low, 1.05 * certificate_time(p, distance) + follow)
        maximum = min(maximum or math.inf, MAX_SEARCHED_SETTLE_TIME)
    else:
        high = max(2.0 * low, 1.05 * certificate_time(p, distance, 1.0) / p.settle_time
                   / math.cos(math.pi / p.polygon_sides))
    capped = False
    if maximum is not None and high > maximum:
        high, capped = maximum, True  # a value the language refuses is no fix; nor is one
        # the search does not simulate
    if high <= low or not _arrives(mission, a, b, starts, until, **{key: high}):
        # a failure at the search's own cap is "longer than searched", not "never"
        return math.inf if capped and key == "settle_time" else None
    for _ in range(BISECTIONS):
        mid = 0.5 * (low + high)
        if _arrives(mission, a, b, starts, until, **{key: mid}):
            high = mid
        else:
            low = mid
    return high
