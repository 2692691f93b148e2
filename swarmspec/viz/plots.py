"""Figures of a mission and a recorded run (matplotlib, Agg backend, PNG).

  plot_map(ax, mission)            the workspace in the paper's colours (Fig. 1 background)
  plot_run(mission, run, path)     trajectories and formation snapshots
  plot_strip(mission, run, path)   Fig. 1: time panels, what the inputs did in each caption
  plot_abstract(mission, run, path)  Fig. 2: one grid plane per formation, the abstract run
  (`figures.py` draws all of these for one run, and the GIF of `animation.py`)

The paper's Fig. 3 is in `paper_figures.py`. The drawing helpers here (robot
discs, trajectories, legend handles, figure and PNG) are shared with both.

Colours, by what a region is in the mission, never by its name (`region_colors`,
docs/simulation.md): obstacles red, the start region yellow, the goal regions (those a
liveness guarantee names) blues, every other region a light colour; each region its own
colour, labelled with its name and listed in the legend.
"""

from __future__ import annotations

import colorsys
import textwrap
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.axes import Axes  # noqa: E402
from matplotlib.collections import PatchCollection  # noqa: E402
from matplotlib.colors import to_hex  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Circle, Patch, Rectangle  # noqa: E402

from swarmspec import files, formula  # noqa: E402
from swarmspec.controller.program import State  # noqa: E402
from swarmspec.mission import OBSTACLE, ClauseKind, Mission  # noqa: E402
from swarmspec.record import Letter, Run  # noqa: E402

HOME_COLOR = "#f7d33c"      # yellow
GOAL_COLOR = "#3f7fd6"      # blue
OBSTACLE_COLOR = "#d93b30"  # red
FREE_COLOR = "#ffffff"
GRID_COLOR = "#9a9a9a"
PATH_COLOR = "#1f4fd1"      # the abstract run (Fig. 2)
PALETTE = ("#bfe3b4", "#d9c8ec", "#ffd9b0", "#b9e3e8", "#f3c4d6", "#e0e0a8", "#c9d7f2")
CAPTION_WIDTH = 30
"""Characters per line of a strip panel's caption: at 9 pt, narrower than a panel."""
CAPTION_CHANGES = 2
"""Changes of one input a strip caption lists one by one; more are merged into a count."""
ROBOT_COLORS = ("#1b9e77", "#d95f02", "#7570b3", "#e7298a", "#66a61e", "#e6ab02",
                "#a6761d", "#666666", "#1f78b4", "#b2df8a")

GOAL_COLORS = (GOAL_COLOR, "#1b3f8a", "#8fb8ec", "#2a9d9d", "#5b5bd6", "#0b6fa4")
"""Blues (and blue-greens) for the goal regions, in the order the mission declares them."""


def robot_color(i: int) -> str:
    return ROBOT_COLORS[i % len(ROBOT_COLORS)]


def _spread(palette: Sequence[str], count: int, saturation: float, value: float,
            hues: tuple[float, float] = (0.0, 1.0)) -> list[str]:
    """`count` distinct colours: the palette's while it lasts, else `count` evenly spaced
    hues in `hues` (so that no two regions ever share a colour, however many there are)."""
    if count <= len(palette):
        return list(palette[:count])
    lo, hi = hues
    return [to_hex(colorsys.hsv_to_rgb(lo + (hi - lo) * k / count, saturation, value))
            for k in range(count)]


def start_region(mission: Mission) -> str | None:
    """The region drawn as the start: the first declared that holds every start cell."""
    cells = set(mission.start.cells)
    return next((r.name for r in mission.regions
                 if r.name != OBSTACLE and cells <= r.cells), None)


def region_roles(mission: Mission) -> dict[str, str]:
    """Region name -> "obstacle", "start" (`start_region`), "goal" (named in a liveness
    guarantee: a place the swarm must keep visiting) or "other"."""
    named = {a.name for c in mission.guarantees if c.kind is ClauseKind.LIVENESS
             for a in formula.atoms(c.body)}
    start = start_region(mission)
    return {r.name: "obstacle" if r.name == OBSTACLE else "start" if r.name == start
            else "goal" if r.name in named else "other" for r in mission.regions}


def region_colors(mission: Mission) -> dict[str, str]:
    """Region name -> fill colour, by the rule of docs/simulation.md: obstacles red, the
    start region yellow, the goal regions blues, every other region a light colour of its
    own, each in declaration order; no two regions alike, whatever their names."""
    roles = region_roles(mission)
    goals = [name for name, role in roles.items() if role == "goal"]
    others = [name for name, role in roles.items() if role == "other"]
    colors = {name: OBSTACLE_COLOR if role == "obstacle" else HOME_COLOR
              for name, role in roles.items() if role in ("obstacle", "start")}
    colors |= zip(goals, _spread(GOAL_COLORS, len(goals), 0.7, 0.8, (0.5, 0.7)), strict=True)
    # light hues from green to pink: yellow and red mean the start and the obstacles
    colors |= zip(others, _spread(PALETTE, len(others), 0.3, 0.95, (0.25, 0.95)), strict=True)
    return colors


_RANKS = {"other": 1, "start": 2, "goal": 2, "obstacle": 3}
"""Drawing order: light regions first, then the start and the goals, obstacles on top."""


def _label_cell(cells: Sequence[tuple[int, int]], used: set[tuple[int, int]]
                ) -> tuple[int, int] | None:
    """The cell of a region nearest its centroid that has no label yet."""
    free = [c for c in cells if c not in used] or list(cells)
    if not free:
        return None
    cx = sum(c for c, _ in cells) / len(cells)
    cy = sum(r for _, r in cells) / len(cells)
    return min(free, key=lambda c: ((c[0] - cx) ** 2 + (c[1] - cy) ** 2, c))


def plot_map(ax: Axes, mission: Mission, *, labels: bool = True, legend: bool = False,
             alpha: float = 1.0) -> dict[str, str]:
    """Draw the workspace on `ax`; returns region name -> colour (for legends)."""
    grid = mission.grid
    s = grid.cell_size
    colors = region_colors(mission)
    ranks = {name: _RANKS[role] for name, role in region_roles(mission).items()}
    ax.add_patch(Rectangle((0, 0), grid.width, grid.height, facecolor=FREE_COLOR,
                           edgecolor="none", zorder=0))
    used: set[tuple[int, int]] = set()
    texts = []
    for region in sorted(mission.regions, key=lambda r: ranks[r.name]):
        cells = sorted(c for c in region.cells if grid.contains(c))
        if not cells:
            continue
        if region.name != OBSTACLE:
            cells = [c for c in cells if c not in grid.obstacles] or cells
        patches = [Rectangle((c * s, r * s), s, s) for c, r in cells]
        ax.add_collection(PatchCollection(patches, facecolor=colors[region.name],
                                          edgecolor="none", alpha=alpha,
                                          zorder=1 + ranks[region.name] * 0.1))
        if labels and region.name != OBSTACLE:
            cell = _label_cell(cells, used)
            if cell is not None:
                used.add(cell)
                texts.append((cell, region.name, ranks[region.name] == 2))
    fontsize = max(5.0, min(8.0, 60.0 / max(grid.columns, grid.rows)))
    for (c, r), name, strong in texts:  # in the cell's upper left corner, clear of robots
        color = "white" if strong and colors[name] != HOME_COLOR else "#222222"
        ax.text((c + 0.06) * s, (r + 0.94) * s, _short(name), ha="left", va="top",
                fontsize=fontsize, color=color, zorder=2.5,
                fontweight="bold" if strong else "normal")
    # grid lines on every cell boundary
    for c in range(grid.columns + 1):
        ax.plot([c * s, c * s], [0, grid.height], color=GRID_COLOR, lw=0.6, zorder=2.6)
    for r in range(grid.rows + 1):
        ax.plot([0, grid.width], [r * s, r * s], color=GRID_COLOR, lw=0.6, zorder=2.6)
    ax.add_patch(Rectangle((0, 0), grid.width, grid.height, fill=False, edgecolor="black",
                           lw=1.2, zorder=2.7))
    ax.set_xlim(0, grid.width)
    ax.set_ylim(0, grid.height)
    ax.set_aspect("equal")
    step = _tick_step(max(grid.width, grid.height))
    ax.set_xticks(np.arange(0, grid.width + 1e-9, step))
    ax.set_yticks(np.arange(0, grid.height + 1e-9, step))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if legend:
        ax.legend(handles=region_handles(mission), loc="upper left",
                  bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False)
    return colors


def _short(name: str) -> str:
    return name if len(name) <= 9 else name[:8] + "."


def _tick_step(extent: float) -> float:
    for step in (0.5, 1, 2, 5, 10, 20, 50, 100):
        if extent / step <= 6:
            return float(step)
    return 200.0


def region_handles(mission: Mission) -> list[Patch]:
    """One legend entry per region, in its colour: obstacles, start and goals first."""
    colors = region_colors(mission)
    roles = region_roles(mission)
    handles = []
    for region in sorted(mission.regions, key=lambda r: -_RANKS[roles[r.name]]):
        if region.cells:
            handles.append(Patch(facecolor=colors[region.name], edgecolor=GRID_COLOR,
                                 label=region.name))
    return handles


# -- robots and formations ------------------------------------------------------------

def draw_swarm(ax: Axes, points: np.ndarray, radius: float, *, alpha: float = 1.0,
               polygon: bool = True, zorder: float = 5.0,
               order: Sequence[int] | None = None) -> None:
    """Robots as discs of their real radius (robot i in robot i's colour, whichever slot it
    holds) and the formation as a dotted polygon through its slots in order (`order`: the
    robots sorted by the slot they hold, `slot_order`)."""
    pts = np.asarray(points, dtype=float)
    if polygon and len(pts) >= 2:
        ring = pts[list(order)] if order is not None else pts
        closed = np.vstack([ring, ring[:1]]) if len(ring) >= 3 else ring
        ax.plot(closed[:, 0], closed[:, 1], ls=":", color="black", lw=1.1, alpha=alpha,
                zorder=zorder - 0.5)
    for i, (x, y) in enumerate(pts):
        ax.add_patch(Circle((x, y), max(radius, 1e-3), facecolor=robot_color(i),
                            edgecolor="black", lw=0.5, alpha=alpha, zorder=zorder))


def slot_order(run: Run, sample: int) -> list[int] | None:
    """The robots sorted by the slot they are steered to at `sample` (the assignment of the
    letter being carried out then), or None for a record without assignments."""
    t = run.times[sample]
    letter = next((x for x in reversed(run.word) if x.time_chosen <= t), None)
    if letter is None or letter.assignment is None:
        return None
    return [int(i) for i in np.argsort(letter.assignment)]


def snapshot_indices(run: Run, limit: int = 8) -> list[int]:
    """Samples worth a formation snapshot: the start, every reached formation change or
    region entry, then moves spread over the run, the end; at most one per abstract state
    and at most `limit` (thinned out evenly)."""
    times, word = run.times, run.word
    last = len(times) - 1

    def sample(x: Letter) -> int:
        assert x.time_reached is not None  # events and moves are reached letters
        return min(max(int(np.searchsorted(times, x.time_reached)), 0), last)

    events: list[Letter] = []
    moves: list[Letter] = []
    for a, b in zip(word, word[1:], strict=False):
        if b.time_reached is None or (a.cell, a.formation) == (b.cell, b.formation):
            continue
        entered = set(b.props) - set(a.props) - set(b.inputs) - {b.formation}
        (events if b.formation != a.formation or (entered and b.cell != a.cell)
         else moves).append(b)
    chosen: list[tuple[int, State | None]] = \
        [(0, (word[0].cell, word[0].formation))] if word else [(0, None)]
    seen = {chosen[0][1]}
    for x in events:
        if (x.cell, x.formation) not in seen:
            seen.add((x.cell, x.formation))
            chosen.append((sample(x), (x.cell, x.formation)))
    room = limit - len(chosen) - 1
    fresh = [x for x in moves if (x.cell, x.formation) not in seen]
    if room > 0 and fresh:
        for i in np.unique(np.linspace(0, len(fresh) - 1, min(room, len(fresh))).round()
                           .astype(int)):
            x = fresh[int(i)]
            if (x.cell, x.formation) not in seen:
                seen.add((x.cell, x.formation))
                chosen.append((sample(x), (x.cell, x.formation)))
    picks = sorted({k for k, _ in chosen} | {last})
    if len(picks) > limit:
        inner = picks[1:-1]
        keep = np.linspace(0, len(inner) - 1, max(0, limit - 2)).round().astype(int)
        picks = [picks[0], *[inner[i] for i in sorted(set(keep))], picks[-1]]
    return picks


def draw_trajectories(ax: Axes, positions: np.ndarray, lw: float = 1.4,
                      alpha: float = 1.0) -> None:
    for i in range(positions.shape[1]):
        ax.plot(positions[:, i, 0], positions[:, i, 1], color=robot_color(i), lw=lw,
                alpha=alpha, zorder=4, solid_capstyle="round")


def robot_handles(robots: int, limit: int = 6) -> list[Line2D]:
    handles = [Line2D([], [], color=robot_color(i), lw=2, label=f"robot {i}")
               for i in range(min(robots, limit))]
    if robots > limit:
        handles.append(Line2D([], [], color="none", label=f"... {robots} robots"))
    return handles


def formation_handle() -> Line2D:
    return Line2D([], [], ls=":", color="black", marker="o", markersize=4,
                  markerfacecolor="#bbbbbb", label="formation snapshot")


def inputs_text(run: Run, sample: int) -> str:
    if not run.input_names:
        return "no inputs"
    values = run.valuations[int(run.valuation_index[sample])]
    return ", ".join(f'"{n}": {v}' for n, v in zip(run.input_names, values, strict=True))


def _value_text(value: object) -> str:
    return str(value).lower() if isinstance(value, bool) else str(value)


def input_events(run: Run, a: int, b: int) -> list[str]:
    """What each input did over samples a..b-1 (b starts the next panel), one clause per
    input: 'battery: true', 'battery: true -> false at 14.0 s', or, past
    `CAPTION_CHANGES` changes, merged into 'battery: true, 5 changes in 12.0-18.3 s, ends
    false' (a caption lists every change only while it stays short)."""
    if not run.input_names:
        return ["no inputs"]
    last = max(a, b - 1)
    index = run.valuation_index[a: last + 1]
    changes = [a + int(k) + 1 for k in np.flatnonzero(np.diff(index))]
    clauses = []
    for i, name in enumerate(run.input_names):
        first = run.valuations[int(index[0])][i]
        mine = [(k, run.valuations[int(run.valuation_index[k])][i]) for k in changes
                if run.valuations[int(run.valuation_index[k])][i]
                != run.valuations[int(run.valuation_index[k - 1])][i]]
        text = _value_text(first)
        if len(mine) > CAPTION_CHANGES:
            text += (f", {len(mine)} changes in {run.times[mine[0][0]]:.1f}-"
                     f"{run.times[mine[-1][0]]:.1f} s, ends {_value_text(mine[-1][1])}")
        else:
            text += "".join(f" -> {_value_text(v)} at {run.times[k]:.1f} s" for k, v in mine)
        clauses.append(f"{name}: {text}")
    return clauses


def inputs_over(run: Run, a: int, b: int) -> str:
    """`input_events` in one line."""
    return ", ".join(input_events(run, a, b))


def caption(run: Run, a: int, b: int, width: int = CAPTION_WIDTH) -> str:
    """A strip panel's caption: one line per input, each wrapped to `width` characters, so
    that it stays under its own panel and never runs into the next one."""
    return "\n".join("\n".join(textwrap.wrap(clause, width, subsequent_indent="  "))
                     for clause in input_events(run, a, b))


def _moves(run: Run) -> int:
    word = run.word
    return sum(1 for a, b in zip(word, word[1:], strict=False)
               if (a.cell, a.formation) != (b.cell, b.formation))


def new_figure(width: float, height: float) -> Figure:
    return plt.figure(figsize=(width, height), dpi=110)


def save_png(fig: Figure, path: str | Path) -> Path:
    """Write `fig` to `path` as a PNG, atomically (`swarmspec.files`: a failed write leaves
    the previous file), and close it."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with files.replacing(path) as fh:
            fig.savefig(fh, format="png", bbox_inches="tight")
    finally:
        plt.close(fig)
    return path


def plot_run(mission: Mission, run: Run, path: str | Path, *, snapshots: int = 8) -> Path:
    """The map, every robot's trajectory, and formation snapshots at formation changes."""
    fig = new_figure(7.6, 5.6)
    ax = fig.add_subplot(1, 1, 1)
    plot_map(ax, mission)
    draw_trajectories(ax, run.positions)
    for k in snapshot_indices(run, snapshots):
        draw_swarm(ax, run.positions[k], mission.params.radius, order=slot_order(run, k))
    handles = [*robot_handles(run.robots), formation_handle(), *region_handles(mission)]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8,
              frameon=False)
    ax.set_title(f"{mission.name}: {run.robots} robots, {_moves(run)} moves, "
                 f"{run.duration:.1f} s{certified_text(run)}", fontsize=10)
    return save_png(fig, path)


def certified_text(run: Run) -> str:
    """', 97 % of the control steps certified' (the fixed-time certificate), or ''."""
    counts = run.qp_mode_counts()
    if not counts or not run.qp_solves:
        return ""
    return f", {100.0 * counts['certified'] / run.qp_solves:.0f} % of the control steps " \
           "certified"


def _move_samples(run: Run) -> list[int]:
    """Sample indices at which a move (a change of abstract state) was reached."""
    word, out = run.word, []
    for prev, x in zip(word, word[1:], strict=False):
        if x.time_reached is not None and (x.cell, x.formation) != (prev.cell, prev.formation):
            out.append(int(np.searchsorted(run.times, x.time_reached)))
    return out


def strip_end(run: Run) -> int:
    """Last sample worth showing: 1 s after the last move or input change (the swarm only
    holds its state after that)."""
    n = len(run.times)
    changes = (np.flatnonzero(np.diff(run.valuation_index)) + 1).tolist()
    marks = _move_samples(run) + changes
    if not marks or n < 2:
        return n - 1
    settle = int(round(1.0 / max(run.dt, 1e-9)))
    return min(n - 1, max(marks) + settle)


def strip_bounds(run: Run, panels: int = 5) -> list[tuple[int, int]]:
    """Sample ranges [a, b] of the panels over [0, strip_end(run)]: split at input changes
    first, then the panel with the most moves at its middle move."""
    end = strip_end(run)
    panels = max(1, min(panels, end if end > 0 else 1))
    changes = [int(k) for k in np.flatnonzero(np.diff(run.valuation_index)) + 1
               if 0 < k < end]
    if len(changes) > panels - 1:
        keep = np.linspace(0, len(changes) - 1, panels - 1).round().astype(int)
        cuts = sorted({changes[i] for i in keep})
    else:
        cuts = list(changes)
    moves = sorted({k for k in _move_samples(run) if 0 < k < end})
    while len(cuts) < panels - 1:
        edges = [0, *sorted(cuts), end]

        def inside(span: tuple[int, int]) -> list[int]:
            return [k for k in moves if span[0] + 1 < k < span[1] - 1]

        # split the busiest panel (most moves) in the middle of its moves
        spans = sorted(zip(edges, edges[1:], strict=False),
                       key=lambda e: (-len(inside(e)), e[0] - e[1]))
        busy = inside(spans[0])
        if busy:
            cuts.append(busy[len(busy) // 2])
            continue
        a, b = spans[0]
        if b - a < 2:
            break
        cuts.append((a + b) // 2)
    edges = [0, *sorted(set(cuts)), end]
    return [(a, b) for a, b in zip(edges, edges[1:], strict=False) if b > a]


def plot_strip(mission: Mission, run: Run, path: str | Path, panels: int = 5) -> Path:
    """Fig. 1: the run split in time; each panel shows its trajectory segment, the
    formation at its end, and in its caption what the inputs did over it."""
    return save_png(strip_figure(mission, run, panels), path)


def strip_figure(mission: Mission, run: Run, panels: int = 5) -> Figure:
    """The figure of `plot_strip`, not yet saved."""
    bounds = strip_bounds(run, panels)
    count = len(bounds)
    aspect = mission.grid.height / mission.grid.width
    fig = plt.figure(figsize=(2.9 * count + 0.4, 2.5 * aspect + 1.45), dpi=110,
                     layout="constrained")
    axes = fig.subplots(1, count, squeeze=False)[0]
    for p, (ax, (a, b)) in enumerate(zip(axes, bounds, strict=True)):
        plot_map(ax, mission, labels=False)
        draw_trajectories(ax, run.positions[: a + 1], lw=0.8, alpha=0.25)
        draw_trajectories(ax, run.positions[a: b + 1], lw=1.5)
        draw_swarm(ax, run.positions[a], mission.params.radius, alpha=0.35, polygon=False)
        draw_swarm(ax, run.positions[b], mission.params.radius, order=slot_order(run, b))
        target = run.formation_names[int(run.target_formations[max(a, b - 1)])]
        ax.set_title(f"t = {run.times[a]:.1f}–{run.times[b]:.1f} s, {target}", fontsize=9)
        ax.set_xlabel(f"x [m]\n({chr(ord('a') + p)}) {caption(run, a, b)}", fontsize=9,
                      linespacing=1.15)
        if p:
            ax.set_ylabel("")
        ax.tick_params(labelsize=7)
    handles = [*robot_handles(run.robots), formation_handle(), *region_handles(mission)]
    fig.legend(handles=handles, loc="outside lower center", fontsize=8, frameon=False,
               ncol=min(len(handles), 4 * count))
    end = bounds[-1][1] if bounds else 0
    tail = (f" (no moves after t = {run.times[end]:.1f} s of {run.duration:.1f} s)"
            if end < len(run.times) - 1 else "")
    fig.suptitle(f"{mission.name}: the run in {count} panels{tail}", fontsize=10)
    return fig


def plot_abstract(mission: Mission, run: Run, path: str | Path) -> Path:
    """Fig. 2: the abstract state space W x F as one grid plane per formation, stacked
    along z; the run's abstract states as a blue path, the waypoints as red dots."""
    # mplot3d ships no type information
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # type: ignore[import-untyped]  # no stubs

    grid = mission.grid
    s = grid.cell_size
    colors = region_colors(mission)
    ranks = {name: _RANKS[role] for name, role in region_roles(mission).items()}
    names = list(mission.formation_names)
    fig = new_figure(7.0, 6.4)
    ax = fig.add_subplot(1, 1, 1, projection="3d", computed_zorder=False)
    special = {}
    for region in sorted(mission.regions, key=lambda r: ranks[r.name]):
        if ranks[region.name] >= 2:
            for cell in region.cells:
                special[cell] = colors[region.name]
    for z in range(len(names)):
        polys, faces = [], []
        for r in range(grid.rows):
            for c in range(grid.columns):
                x0, y0 = c * s, r * s
                polys.append([(x0, y0, z), (x0 + s, y0, z), (x0 + s, y0 + s, z),
                              (x0, y0 + s, z)])
                faces.append(special.get((c, r), "#f2f2f2"))
        ax.add_collection3d(Poly3DCollection(polys, facecolors=faces, edgecolors="#888888",
                                             linewidths=0.4, alpha=0.55))
    path_pts = np.array([(*grid.center(x.cell), names.index(x.formation))
                         for x in run.word if x.formation in names])
    if len(path_pts):
        ax.plot(path_pts[:, 0], path_pts[:, 1], path_pts[:, 2], color=PATH_COLOR, lw=2.0,
                label="abstract run", zorder=10)
        ax.scatter(path_pts[:, 0], path_pts[:, 1], path_pts[:, 2], color="red", s=26,
                   depthshade=False, label="waypoints", zorder=11)
    ax.set_xlim(0, grid.width)
    ax.set_ylim(0, grid.height)
    ax.set_zlim(-0.2, len(names) - 0.8)
    ax.set_zticks(range(len(names)))
    ax.set_zticklabels(names, fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("formation", labelpad=12)
    try:
        ax.set_box_aspect((grid.width, grid.height, max(grid.width, grid.height) * 0.8))
    except AttributeError:  # pragma: no cover - old matplotlib
        pass
    ax.view_init(elev=22, azim=-58)
    handles = [Line2D([], [], color=PATH_COLOR, lw=2, label="abstract run"),
               Line2D([], [], color="red", marker="o", ls="none", label="waypoints"),
               *[h for h in region_handles(mission) if ranks.get(str(h.get_label()), 0) >= 2]]
    ax.legend(handles=handles, loc="upper left", fontsize=8, frameon=False)
    distinct = len({(x.cell, x.formation) for x in run.word})
    ax.set_title(f"{mission.name}: {_moves(run)} moves through {distinct} abstract states",
                 fontsize=10)
    return save_png(fig, path)
