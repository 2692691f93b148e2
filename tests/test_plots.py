"""Figures are produced, are valid PNG / GIF files and show the map's colours."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import runs
from PIL import GifImagePlugin, Image

from swarmspec.frontend import load_text
from swarmspec.mission import Mission
from swarmspec.record import Run
from swarmspec.viz import plots
from swarmspec.viz.animation import animate
from swarmspec.viz.figures import figures
from swarmspec.viz.paper_figures import (
    FIG3,
    certified_distance,
    fig3_report,
    fig3_trajectory,
    plot_fig3,
    plot_waypoint,
)


@pytest.fixture(scope="module")
def mission() -> Mission:
    return runs.paper_mission()


@pytest.fixture(scope="module")
def run(mission: Mission) -> Run:
    return runs.long_run(mission)


def rgb(path: Path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB"), dtype=int)


def hex_rgb(color: str) -> np.ndarray:
    return np.array([int(color[i:i + 2], 16) for i in (1, 3, 5)])


def count(pixels: np.ndarray, color: str, tol: int = 12) -> int:
    return int(np.all(np.abs(pixels - hex_rgb(color)) <= tol, axis=-1).sum())


def assert_map_colours(pixels: np.ndarray, minimum: int = 200) -> None:
    for color in (plots.OBSTACLE_COLOR, plots.HOME_COLOR, plots.GOAL_COLOR):
        assert count(pixels, color) >= minimum, color


DOCKS = """mission docks
workspace 5 x 2 cell 1.0
map
  A B C . .
  H . . . G
end
legend
  H = home
  A = dock_a
  B = dock_b
  C = dock_c
  G = goal
end
swarm
  robots 1
  radius 0.05
end
formation one = (0, 0)
start home one
guarantee always eventually goal
guarantee always eventually dock_b
"""


def test_region_colours_follow_the_mission_not_the_names() -> None:
    """The start region is yellow, the goals blue, every region its own colour: `home` and
    three `dock_*` regions (all "home-like" names) no longer look alike."""
    result = load_text(DOCKS)
    assert result.mission is not None, result.diagnostics
    colors = plots.region_colors(result.mission)
    assert colors["obstacle"] == plots.OBSTACLE_COLOR and colors["home"] == plots.HOME_COLOR
    assert colors["goal"] in plots.GOAL_COLORS and colors["dock_b"] in plots.GOAL_COLORS
    assert colors["dock_a"] in plots.PALETTE and colors["dock_c"] in plots.PALETTE
    assert len(set(colors.values())) == len(colors), colors
    labels = [str(h.get_label()) for h in plots.region_handles(result.mission)]
    assert sorted(labels) == sorted(r.name for r in result.mission.regions if r.cells)


def test_many_regions_still_distinct() -> None:
    """More regions than the palette has colours: each still gets its own."""
    names = [f"zone{k}" for k in range(12)]
    row = " ".join(chr(ord("a") + k) for k in range(12))
    legend = "\n".join(f"  {chr(ord('a') + k)} = {n}" for k, n in enumerate(names))
    text = (f"mission many\nworkspace 12 x 2 cell 1.0\nmap\n  {row}\n  H {'. ' * 11}\nend\n"
            f"legend\n  H = home\n{legend}\nend\nswarm\n  robots 1\n  radius 0.05\nend\n"
            "formation one = (0, 0)\nstart home one\n")
    result = load_text(text)
    assert result.mission is not None, result.diagnostics
    colors = plots.region_colors(result.mission)
    assert len(set(colors.values())) == len(colors) == 14


def test_plot_map(tmp_path: Path, mission: Mission) -> None:
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    colors = plots.plot_map(ax, mission, legend=True)
    assert colors["home"] == plots.HOME_COLOR and colors["goal"] == plots.GOAL_COLOR
    assert ax.get_xlabel() == "x [m]" and ax.get_aspect() == 1.0
    fig.savefig(tmp_path / "map.png")
    plt.close(fig)
    assert_map_colours(rgb(tmp_path / "map.png"))


def test_plot_run(tmp_path: Path, mission: Mission, run: Run) -> None:
    path = plots.plot_run(mission, run, tmp_path / "run.png")
    pixels = rgb(path)
    assert pixels.shape[0] > 300 and pixels.shape[1] > 500
    assert_map_colours(pixels)
    for i in range(run.robots):  # every trajectory is drawn
        assert count(pixels, plots.robot_color(i), 20) > 50


def test_snapshots_at_formation_changes(run: Run) -> None:
    picks = plots.snapshot_indices(run, limit=8)
    assert picks[0] == 0 and picks[-1] == len(run.times) - 1 and len(picks) <= 8


@pytest.mark.slow  # draws whole runs
def test_strip_panels_split_at_input_changes(tmp_path: Path, mission: Mission, run: Run) -> None:
    bounds = plots.strip_bounds(run, 5)
    assert len(bounds) == 5
    changes = set((np.flatnonzero(np.diff(run.valuation_index)) + 1).tolist())
    assert changes <= {a for a, _ in bounds}
    assert bounds[0][0] == 0 and bounds[-1][1] == len(run.times) - 1
    path = plots.plot_strip(mission, run, tmp_path / "strip.png")
    pixels = rgb(path)
    assert pixels.shape[1] > 3 * pixels.shape[0]
    assert_map_colours(pixels, 1000)


def test_strip_captions_say_what_the_inputs_did_over_the_panel(run: Run) -> None:
    changes = (np.flatnonzero(np.diff(run.valuation_index)) + 1).tolist()
    assert changes, "the long run changes its inputs"
    k = changes[0]
    name = run.input_names[0]
    before = run.valuations[int(run.valuation_index[k - 1])][0]
    after = run.valuations[int(run.valuation_index[k])][0]
    text = plots.inputs_over(run, 0, k + 2)  # a panel with the change inside
    assert text.startswith(f"{name}: {str(before).lower()} -> {str(after).lower()} "
                           f"at {run.times[k]:.1f} s")
    # a panel that ends where the change happens does not show it (the next one starts
    # with the new value), and a panel after it starts with the new value
    assert plots.inputs_over(run, 0, k) == f"{name}: {str(before).lower()}"
    assert plots.inputs_over(run, k, k + 1) == f"{name}: {str(after).lower()}"


@pytest.mark.slow  # draws whole runs
def test_strip_without_input_changes(tmp_path: Path, mission: Mission) -> None:
    short = runs.good_run(mission)
    assert len(plots.strip_bounds(short, 3)) == 3
    assert rgb(plots.plot_strip(mission, short, tmp_path / "s.png", panels=3)).size > 0


def test_plot_abstract(tmp_path: Path, mission: Mission, run: Run) -> None:
    pixels = rgb(plots.plot_abstract(mission, run, tmp_path / "abstract.png"))
    assert count(pixels, "#ff0000", 40) > 50          # waypoints
    assert count(pixels, plots.PATH_COLOR, 30) > 100   # the blue path


def test_plot_waypoint(tmp_path: Path) -> None:
    t = np.linspace(0, 3.5, 50)
    start = np.array([(0.25, 0.6), (0.6, 0.6), (0.95, 0.6)])
    end = np.array([(4.2, 4.5), (3.94, 4.05), (4.46, 4.05)])
    s = (t / t[-1])[:, None, None]
    traj = (1 - s) * start + s * end + 0.6 * np.sin(np.pi * s) * np.array([1.0, -1.0])
    path = plot_waypoint(traj, (2.1, 2.8), 0.6, (4.2, 4.2), 0.15, tmp_path / "w.png",
                         times=t, settle_time=4.0)
    pixels = rgb(path)
    assert count(pixels, plots.OBSTACLE_COLOR, 40) > 500
    assert count(pixels, "#a6d8b2", 30) > 50  # the translucent green waypoint region


def test_fig3_with_the_qp(tmp_path: Path) -> None:
    pytest.importorskip("casadi")
    try:
        run = fig3_trajectory()
    except ImportError as exc:  # the QP module is being developed elsewhere
        pytest.skip(f"refine.qp not usable: {exc}")
    times, traj = run.times, run.positions
    assert run.reached and times[-1] <= FIG3["settle_time"]
    # O is farther than the certificate reaches: the first steps run with delta1 > 0
    assert len(run.certified) == len(times) - 1 and 0 < run.certified.mean() < 1
    assert (run.delta1[~run.certified] > 0).all() and (run.delta1[run.certified] <= 1e-6).all()
    assert 0 < run.uncertified_until < times[-1]
    assert certified_distance(run.params) < np.linalg.norm(np.subtract(FIG3["waypoint"],
                                                                       FIG3["start"]))
    near = fig3_trajectory(start=(3.3, 3.0))  # 1.5 m away: inside the certificate
    assert near.reached and near.certified.all(), fig3_report(near)
    centre, radius = np.array(FIG3["obstacle"]), FIG3["obstacle_radius"]
    assert np.linalg.norm(traj - centre, axis=2).min() >= radius + FIG3["robot_radius"] \
        - 1e-2
    assert rgb(plot_fig3(tmp_path / "fig3.png")).size > 0


def test_animate(tmp_path: Path, mission: Mission, run: Run) -> None:
    path = animate(mission, run, tmp_path / "run.gif", max_frames=6)
    with Image.open(path) as im:
        assert isinstance(im, GifImagePlugin.GifImageFile)
        assert im.format == "GIF" and im.n_frames == 6
        im.seek(3)
        assert_map_colours(np.asarray(im.convert("RGB"), dtype=int), 100)


@pytest.mark.slow  # draws whole runs
def test_any_region_names(tmp_path: Path) -> None:
    text = """mission other
workspace 4 x 3 cell 0.5
map
  . . D .
  # . . .
  S . . #
end
legend
  S = dock
  D = target
end
region zone_a = cells (1,0) (2,0)
region zone_b = cells (1,1)
swarm
  robots 2
  radius 0.05
  separation 0.2
  max_speed 2.0
end
formation pair = (-0.1, 0) (0.1, 0)
input wind : bool = false
start dock pair
guarantee always !obstacle
guarantee always eventually target
guarantee always eventually (zone_a | zone_b)
"""
    result = load_text(text)
    assert result.mission is not None, result.diagnostics
    m = result.mission
    steps: list[runs.Step] = [((0, 0), "pair", {"wind": False}), ((1, 0), "pair", {"wind": False}),
                              ((1, 1), "pair", {"wind": True}), ((2, 2), "pair", {"wind": True})]
    r = runs.build_run(m, steps, step_time=1.0)
    pixels = rgb(plots.plot_run(m, r, tmp_path / "other.png"))
    assert_map_colours(pixels, 100)
    # target, zone_a and zone_b are goals (named in liveness guarantees): three blues
    assert count(pixels, plots.GOAL_COLORS[1]) > 100 and count(pixels, plots.GOAL_COLORS[2]) > 50
    assert rgb(plots.plot_strip(m, r, tmp_path / "other_strip.png", panels=2)).size
    assert rgb(plots.plot_abstract(m, r, tmp_path / "other_abstract.png")).size


@pytest.mark.slow  # draws whole runs
def test_figures_for_one_run(tmp_path: Path, mission: Mission) -> None:
    short = runs.good_run(mission)
    out = figures(mission, short, tmp_path / "figs", max_frames=4)
    assert [p.name for p in out] == ["run.png", "strip.png", "abstract.png", "run.gif"]
    assert all(p.stat().st_size > 1000 for p in out)
    with Image.open(out[-1]) as im:
        assert isinstance(im, GifImagePlugin.GifImageFile)
        assert im.n_frames == 4


def test_strip_skips_a_static_tail(mission: Mission) -> None:
    parked = runs.build_run(mission, runs.GOOD_STEPS, hold=30.0)
    end = plots.strip_end(parked)
    assert end < len(parked.times) - 1
    reached = parked.word[-1].time_reached
    assert reached is not None
    assert parked.times[end] == pytest.approx(reached + 1.0)
    bounds = plots.strip_bounds(parked, 5)
    assert len(bounds) == 5 and bounds[-1][1] == end


def test_the_formation_outline_follows_the_slots_not_the_robot_numbers(run: Run) -> None:
    """Issue 11: robot i keeps its colour whichever slot it holds; the dotted outline goes
    through the slots in order (the robots sorted by their letter's assignment)."""
    from dataclasses import replace

    assert plots.slot_order(run, 10) is None  # hand-made letters record no assignment
    word = tuple(replace(x, assignment=(2, 0, 1)) for x in run.word)
    assert plots.slot_order(replace(run, word=word), 10) == [1, 2, 0]
    assert plots.robot_color(0) != plots.robot_color(1)


def test_strip_captions_never_overlap(mission: Mission) -> None:
    """Several input changes inside one panel: the captions are wrapped under their own
    panel (and the changes merged past a few), so no caption runs into the next one."""
    flips: list[runs.Step] = [(cell, f, {"battery": k % 2 == 0})
                              for k, (cell, f, _) in enumerate(runs.GOOD_STEPS)]
    run = runs.build_run(mission, flips, step_time=1.0)
    fig = plots.strip_figure(mission, run, panels=3)
    try:
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()  # type: ignore[attr-defined]  # Agg has one
        boxes = [ax.xaxis.label.get_window_extent(renderer) for ax in fig.axes]
    finally:
        import matplotlib.pyplot as plt
        plt.close(fig)
    assert len(boxes) == 3
    for left, right in zip(boxes, boxes[1:], strict=False):
        assert left.x1 <= right.x0, (left, right)
    assert "changes in" in plots.inputs_over(run, 0, len(run.times) - 1)


def test_robot_numbering_in_the_legend_starts_at_0() -> None:
    """Plots name robot i as row i of the positions array, as every message does."""
    labels = [h.get_label() for h in plots.robot_handles(3)]
    assert labels == ["robot 0", "robot 1", "robot 2"]
