"""What a mission will cost to synthesize, checked before any game is built (E215).

Synthesis keeps the inputs symbolic, so a game's size is its abstract states — free cells x
formations: the DFTS, the BDD game and the fixpoint all grow with them. Inputs cost by their
values: the strategy's decision tables branch on every value of an enumerated input. A
mission beyond either limit is refused here, with its cost spelled out.
"""

from __future__ import annotations

from collections.abc import Mapping

from swarmspec.diagnostics import Note, Span, error
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.context import Context
from swarmspec.limits import (
    BYTES_PER_GAME_STATE,
    MAX_GAME_STATES,
    MAX_INPUT_VALUES,
    SECONDS_PER_GAME_STATE,
)
from swarmspec.mission import Formation, Grid, Input


def check_game_size(ctx: Context, grid: Grid | None, formations: Mapping[str, Formation],
                    inputs: Mapping[str, Input]) -> None:
    """E215 when free cells x formations exceeds MAX_GAME_STATES, or an input has more than
    MAX_INPUT_VALUES values."""
    for declared in inputs.values():
        if len(declared.domain) > MAX_INPUT_VALUES:
            ctx.report(error(
                "E215", f"input '{declared.name}' has {len(declared.domain):,} values, more "
                        f"than the {MAX_INPUT_VALUES:,} synthesis handles: the strategy "
                        "branches on every value", declared.span,
                suggestion="split it into several inputs, or keep only the values the "
                           "mission's formulas tell apart"))
    if grid is None or not formations:
        return
    free = grid.columns * grid.rows - sum(grid.contains(c) for c in grid.obstacles)
    states = free * len(formations)
    if states <= MAX_GAME_STATES:
        return
    workspace = ctx.single(sx.WorkspaceStmt, "workspace")
    ctx.report(error(
        "E215", f"this mission's game has {states:,} abstract states ({free:,} free cells x "
                f"{len(formations)} formations), more than the {MAX_GAME_STATES:,} synthesis "
                f"accepts (about {_cost(MAX_GAME_STATES)}): this one would need about "
                f"{_cost(states)}",
        workspace.span if workspace else Span.point(ctx.file, 1, 1),
        notes=[Note("every (cell, formation) pair is a state of the game; inputs are kept "
                    "symbolic and do not multiply it")],
        suggestion="use larger cells (fewer of them) or fewer formations"))


def _cost(states: int) -> str:
    """Memory and time synthesis is measured to spend on `states`, e.g. '1.7 GB and 121 s'."""
    seconds = states * SECONDS_PER_GAME_STATE
    return f"{states * BYTES_PER_GAME_STATE / 1e9:.1f} GB and {seconds:.0f} s"
