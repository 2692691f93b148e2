"""The environment's counter-play on the map (`swarmspec explain --plot`), drawn as the run
figures are: the swarm's abstract states as its formation at each cell centre, the prefix
as a blue path, the loop in red, step numbers and the inputs where they change."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D

from swarmspec.controller.program import Valuation
from swarmspec.mission import Mission
from swarmspec.synthesis.counter import Play
from swarmspec.viz.plots import (
    PATH_COLOR,
    draw_swarm,
    new_figure,
    plot_map,
    region_handles,
    save_png,
)

LOOP_COLOR = "#c0392b"


def _inputs(mission: Mission, valuation: Valuation) -> str:
    return ", ".join(f"{i.name}={str(i.domain[v]).lower()}"
                     for i, v in zip(mission.inputs, valuation, strict=True))


def plot_counter_play(mission: Mission, play: Play, path: str | Path) -> Path:
    grid = mission.grid
    names = mission.formation_names
    fig = new_figure(7.6, 5.6)
    ax = fig.add_subplot(1, 1, 1)
    plot_map(ax, mission)
    centres = np.array([grid.center((c, r)) for _, c, r in (p.state for p in play.positions)])
    loop = play.loop if play.loop is not None else len(centres)
    if loop > 0:
        prefix = centres[:loop + 1] if loop < len(centres) else centres
        ax.plot(prefix[:, 0], prefix[:, 1], color=PATH_COLOR, lw=2.0, zorder=4)
    if play.loop is not None:
        ring = np.vstack([centres[loop:], centres[loop:loop + 1]])
        ax.plot(ring[:, 0], ring[:, 1], color=LOOP_COLOR, lw=2.4, ls="--", zorder=4.2)
    shown: set[tuple[int, int, int]] = set()
    last = None
    for k, pos in enumerate(play.positions):
        f, c, r = pos.state
        x, y = grid.center((c, r))
        if pos.state not in shown:
            shown.add(pos.state)
            offsets = np.asarray(mission.formation(names[f]).offsets, dtype=float)
            draw_swarm(ax, offsets + (x, y), mission.params.radius, alpha=0.8)
        text = str(k)
        if mission.inputs and pos.inputs != last:
            text += f": {_inputs(mission, pos.inputs)}"
        last = pos.inputs
        ax.annotate(text, (x, y), xytext=(4, -10 - 7 * (k % 2)), textcoords="offset points",
                    fontsize=7, color=LOOP_COLOR if k >= loop else "#1a1a1a", zorder=6)
    if play.loop is None and play.blocked is not None:
        end = play.positions[-1].state
        ax.plot(*grid.center((end[1], end[2])), marker="X", color=LOOP_COLOR, ms=14,
                zorder=6)
    handles = [Line2D([], [], color=PATH_COLOR, lw=2, label="prefix"),
               Line2D([], [], color=LOOP_COLOR, lw=2, ls="--", label="loop (forever)"),
               *region_handles(mission)]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8,
              frameon=False)
    ending = (f"loop from step {play.loop}" if play.loop is not None
              else "the swarm is left without a move")
    ax.set_title(f"{mission.name}: the environment's counter-play, {len(play.positions)} "
                 f"steps, {ending}", fontsize=10)
    return save_png(fig, path)
