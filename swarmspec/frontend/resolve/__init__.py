"""Syntax tree -> `Mission`: name resolution and every semantic check.

The resolver never stops at the first problem: each check records its
diagnostics and the pass goes on, so a user sees every error of a file in
one run. A `Mission` is produced only when no error was found.

The parts run in a fixed order, each handed, as plain values, what the earlier
ones produced: `grid` (workspace, map, legend), `declarations` (the names,
inputs, formations, `only`, `start`), `regions` (the region algebra), `params`
(the swarm and control blocks), `formulas` (assumptions and guarantees) and
`gr1` (their GR(1) classes). `context` holds the one thing they share: the
diagnostics and the namespace.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from swarmspec.diagnostics import Diagnostic
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.budget import check_game_size
from swarmspec.frontend.resolve.context import RESERVED, Context, did_you_mean
from swarmspec.frontend.resolve.declarations import (
    declare_names,
    formations,
    inputs,
    mission_name,
    only_rules,
    start,
)
from swarmspec.frontend.resolve.formulas import Scope, clauses
from swarmspec.frontend.resolve.gr1 import classify
from swarmspec.frontend.resolve.grid import legend_regions, workspace
from swarmspec.frontend.resolve.params import CONTROL_PARAMS, SWARM_PARAMS, parameters
from swarmspec.frontend.resolve.regions import regions
from swarmspec.limits import MAX_CELLS, MAX_DEFINE_DEPTH
from swarmspec.mission import Mission

__all__ = ["CONTROL_PARAMS", "MAX_CELLS", "MAX_DEFINE_DEPTH", "RESERVED", "SWARM_PARAMS",
           "ResolveResult", "classify", "did_you_mean", "resolve"]


@dataclass(frozen=True)
class ResolveResult:
    mission: Mission | None
    diagnostics: tuple[Diagnostic, ...]


def resolve(tree: sx.File, source_text: str) -> ResolveResult:
    ctx = Context(tree, source_text)
    mission = _mission(ctx)
    return ResolveResult(mission, tuple(ctx.diagnostics))


def _mission(ctx: Context) -> Mission | None:
    """Run every part in order; the mission, or None if any part reported an error."""
    name = mission_name(ctx)
    grid, map_stmt = workspace(ctx)
    legend = legend_regions(ctx, grid, map_stmt)
    named = declare_names(ctx)
    all_regions = regions(ctx, grid, legend, named.regions)
    given = parameters(ctx)
    declared_inputs = inputs(ctx)
    declared_formations = formations(ctx, given, grid)
    check_game_size(ctx, grid, declared_formations, declared_inputs)
    only = only_rules(ctx, declared_formations, all_regions)
    started = start(ctx, grid, all_regions, declared_formations, only)
    assumptions, guarantees = clauses(
        ctx, Scope(all_regions, declared_formations, declared_inputs, named.defines))
    if ctx.broken or any(d.is_error for d in ctx.diagnostics):
        return None  # a broken statement is a syntax error: no mission, whatever else holds
    assert grid is not None and given.params is not None and given.swarm_span is not None
    assert started is not None
    return Mission(
        name=name,
        file=ctx.file,
        source_sha256=hashlib.sha256(ctx.source_text.encode("utf-8")).hexdigest(),
        grid=grid,
        regions=all_regions.regions,
        formations=tuple(declared_formations.values()),
        inputs=tuple(declared_inputs.values()),
        only=only,
        start=started,
        params=given.params,
        param_spans=given.param_spans(),
        swarm_span=given.swarm_span,
        assumptions=assumptions,
        guarantees=guarantees,
    )
