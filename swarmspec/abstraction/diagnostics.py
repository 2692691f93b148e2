"""Lint checks that need the abstraction: what the map's geometry leaves the swarm.

Like the front end's lint (`frontend/lint.py`), a tuple of small pure checks; each
takes the mission and its geometric DFTS (built once by the pipeline and shared
with synthesis) and yields diagnostics.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np

from swarmspec.abstraction import reach
from swarmspec.abstraction.dfts import Dfts
from swarmspec.abstraction.explain import why_missing
from swarmspec.abstraction.timing import certificate_time, one_cell_move
from swarmspec.diagnostics import Diagnostic, Note, warning
from swarmspec.mission import ClauseKind, Mission

Check = Callable[[Mission, Dfts], Iterator[Diagnostic]]


def unusable_formations(mission: Mission, dfts: Dfts) -> Iterator[Diagnostic]:
    """Formations the map leaves no room for (the transition system has no state in them)."""
    names = dfts.unusable_formations()
    free = mission.grid.free_cells()
    for formation in mission.formations:
        if formation.name not in names:
            continue
        example = next((r for cell in free[:1] if (r := why_missing(
            mission, cell, formation.name))), None)
        yield warning("W702", f"formation '{formation.name}' fits in no free cell of the map: "
                              "the swarm can never use it", formation.span,
                      notes=[Note(f"e.g. at {free[0]}: {example}")] if example else [],
                      suggestion="make the offsets smaller, the cells larger, or relax the "
                                 "'only' rules")


def settle_time_below_certificate(mission: Mission, dfts: Dfts) -> Iterator[Diagnostic]:
    """settle_time shorter than the fixed-time certificate of a one-cell move needs
    (`timing.certificate_time`, from the farthest arrival)."""
    p = mission.params
    if not dfts.moves.any():
        return
    distance = one_cell_move(p, mission.grid.cell_size)
    need = certificate_time(p, distance)
    if p.settle_time >= need:
        return
    span = (mission.param_span("settle_time") or mission.param_span("max_speed")
            or mission.swarm_span)
    speed = p.max_speed * need / p.settle_time
    yield warning(
        "W403", f"settle_time {p.settle_time:g} s is below the {need:.2f} s the fixed-time "
                f"certificate of a one-cell move needs: a {distance:g} m move (one cell, from "
                f"goal_tolerance short of the centre) at {p.speed_apothem:.3g} m/s "
                f"(max_speed {p.max_speed:g} m/s in the speed polygon's slowest direction)",
        span, notes=[Note("with delta1 <= 0 the centroid CLF needs 2 D |u| >= a (h^g1 + h^g2), "
                          "a = mu pi / (2 settle_time), h = D^2 - goal_tolerance^2, all along "
                          "the move (docs/refinement.md)"),
                     Note("below it the controller still moves, at full speed, without the "
                          "guarantee: a move is kept only where simulation shows it arrives "
                          "in time")],
        suggestion=f"set settle_time >= {math.ceil(need * 100) / 100:g} or max_speed >= "
                   f"{math.ceil(speed * 100) / 100:g}")


def only_leaves_no_formation(mission: Mission, dfts: Dfts) -> Iterator[Diagnostic]:
    """`only` rules under which no allowed formation fits some free cell of the region
    (though another formation would): the swarm can never be in those cells."""
    if not mission.only:
        return
    bare = reach.without_only(mission)  # geometry alone
    names = mission.formation_names
    for rule in mission.only:
        region = mission.region(rule.region).cells
        allowed = [names.index(f) for f in rule.formations]
        closed = sorted(cell for cell in region
                        if mission.grid.contains(cell) and bare.exists[:, cell[0], cell[1]].any()
                        and not bare.exists[allowed, cell[0], cell[1]].any())
        if not closed:
            continue
        c, r = closed[0]
        why = "; ".join(f"{f}: {why_missing(mission, (c, r), f)}" for f in rule.formations)
        yield warning("W709", f"under this rule no allowed formation fits in "
                              f"{reach.cells_text(closed)} of '{rule.region}': the swarm can "
                              "never be there", rule.span,
                      notes=[Note(f"at ({c},{r}): {why}")],
                      suggestion="allow a formation that fits there, or leave those cells out "
                                 "of the region")


def unreachable_liveness(mission: Mission, dfts: Dfts) -> Iterator[Diagnostic]:
    """Liveness guarantees that hold in no state the start reaches (by the map and the
    `only` rules; the QP stage's pruning comes later, in `check`)."""
    live = [c for c in mission.guarantees if c.kind is ClauseKind.LIVENESS]
    if not live or not dfts.exists.any():
        return
    seen: np.ndarray | None = None
    for clause in live:
        target = reach.goal_table(mission, clause.body)
        if not target.any():
            continue  # a contradiction: not a question of reachability
        seen = reach.reachable(dfts, reach.start_keys(mission)) if seen is None else seen
        if (target & seen).any():
            continue
        found = reach.diagnose(mission, dfts, dfts, (), clause)
        if found is None:
            continue
        yield warning("W710", "no state where this liveness guarantee holds is reachable "
                              f"from the start: {found.message}", clause.span,
                      notes=[Note("the rule", r.span)
                             for r in found.rules],
                      suggestion="the mission is unrealizable: 'swarmspec explain' says more")


CHECKS: tuple[Check, ...] = (unusable_formations, settle_time_below_certificate,
                             only_leaves_no_formation, unreachable_liveness)


def run(mission: Mission, dfts: Dfts) -> list[Diagnostic]:
    return [d for check in CHECKS for d in check(mission, dfts)]
