"""A GIF of a recorded run: robots, trails, the formation, the target cell, the inputs.

The static map is rendered once and every frame blits the moving artists onto
it (Agg buffer -> Pillow), about ten times faster than a FuncAnimation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Rectangle
from matplotlib.text import Text
from PIL import Image

from swarmspec import files
from swarmspec.mission import Mission
from swarmspec.record import Run
from swarmspec.viz.plots import inputs_text, plot_map, robot_color, slot_order


@dataclass(frozen=True)
class _Movers:
    """The artists that change from frame to frame (drawn animated, over the map)."""

    trails: list[Line2D]
    discs: list[Circle]
    outline: Line2D
    target: Rectangle
    title: Text

    def all(self) -> tuple[Artist, ...]:
        """In drawing order: the target cell under the trails, the discs, the title."""
        return (self.target, *self.trails, self.outline, *self.discs, self.title)


def _movers(ax: Axes, robots: int, radius: float, cell_size: float) -> _Movers:
    trails = [ax.plot([], [], color=robot_color(i), lw=1.2, zorder=4, animated=True)[0]
              for i in range(robots)]
    discs = [Circle((0, 0), radius, facecolor=robot_color(i), edgecolor="black", lw=0.5,
                    zorder=5, animated=True) for i in range(robots)]
    for disc in discs:
        ax.add_patch(disc)
    outline = ax.plot([], [], ls=":", color="black", lw=1.1, zorder=4.5, animated=True)[0]
    target = Rectangle((0, 0), cell_size, cell_size, fill=False, edgecolor="black", lw=1.8,
                       ls="--", zorder=3, animated=True)
    ax.add_patch(target)
    title = ax.text(0.5, 1.02, "", transform=ax.transAxes, ha="center", va="bottom",
                    fontsize=9, animated=True)
    return _Movers(trails, discs, outline, target, title)


def _show_sample(movers: _Movers, run: Run, k: int, span: int, cell_size: float) -> None:
    """Move the artists to sample k, with trails of `span` samples."""
    a = max(0, k - span)
    for i, (trail, disc) in enumerate(zip(movers.trails, movers.discs, strict=True)):
        trail.set_data(run.positions[a:k + 1, i, 0], run.positions[a:k + 1, i, 1])
        disc.center = (float(run.positions[k, i, 0]), float(run.positions[k, i, 1]))
    order = slot_order(run, k)
    pts = run.positions[k] if order is None else run.positions[k][order]
    closed = np.vstack([pts, pts[:1]]) if run.robots >= 3 else pts
    movers.outline.set_data(closed[:, 0], closed[:, 1])
    c, r = (int(v) for v in run.target_cells[k])
    movers.target.set_xy((c * cell_size, r * cell_size))
    form = run.formation_names[int(run.target_formations[k])]
    movers.title.set_text(f"t = {run.times[k]:5.1f} s   target ({c}, {r}) {form}\n"
                          f"{inputs_text(run, k)}")


def animate(mission: Mission, run: Run, path: str | Path, *, max_frames: int = 200,
            fps: int = 10, trail: float = 3.0, dpi: int = 80) -> Path:
    """A GIF of the run: robots, trails of `trail` seconds, the formation, the current
    target cell (dashed) and the inputs in the title; at most `max_frames` frames."""
    n = len(run.times)
    frames = np.unique(np.linspace(0, n - 1, max(1, min(max_frames, n))).round().astype(int))
    # a bare Agg canvas, not pyplot's: blitting needs Agg's buffer whatever the backend
    fig = Figure(figsize=(5.6, 5.0), dpi=dpi)
    canvas = FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    plot_map(ax, mission)
    s = mission.grid.cell_size
    movers = _movers(ax, run.robots, max(mission.params.radius, 1e-3), s)
    span = max(1, int(round(trail / max(run.dt, 1e-9))))
    canvas.draw()
    background = canvas.copy_from_bbox(fig.bbox)
    images = []
    for k in (int(v) for v in frames):
        canvas.restore_region(background)
        _show_sample(movers, run, k, span, s)
        for artist in movers.all():
            ax.draw_artist(artist)
        canvas.blit(fig.bbox)
        rgba = np.asarray(canvas.buffer_rgba())
        images.append(Image.fromarray(rgba[..., :3].copy()).quantize(colors=64))
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with files.replacing(path) as fh:
        images[0].save(fh, format="GIF", save_all=True, append_images=images[1:],
                       duration=max(20, int(round(1000 / fps))), loop=0)
    return path
