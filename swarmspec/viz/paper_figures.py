"""The paper's Fig. 3: one waypoint reached in fixed time past a round obstacle.

  plot_waypoint(positions, ...)    trajectories, formation snapshots, obstacle, waypoint
  fig3_trajectory()                the FIG3 scenario simulated with the refinement QP, with
                                   the fixed-time certificate of every control step
  certified_distance(params)       how far from a waypoint the certificate can hold
  plot_fig3(path)                  the two together (`swarmspec demo-waypoint`)
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any, NamedTuple, TypedDict

import numpy as np
from matplotlib.patches import Circle, Patch

from swarmspec.controller.params import QpParams
from swarmspec.viz.plots import (
    OBSTACLE_COLOR,
    draw_swarm,
    draw_trajectories,
    formation_handle,
    new_figure,
    robot_handles,
    save_png,
)

WAYPOINT_COLOR = "#3aa655"  # green


class Fig3Scenario(TypedDict):
    start: tuple[float, float]
    start_offsets: tuple[tuple[float, float], ...]
    waypoint: tuple[float, float]
    offsets: tuple[tuple[float, float], ...]
    obstacle: tuple[float, float]
    obstacle_radius: float
    robot_radius: float
    settle_time: float


FIG3: Fig3Scenario = {
    "start": (0.6, 0.6),
    "start_offsets": ((-0.35, 0.0), (0.0, 0.0), (0.35, 0.0)),
    "waypoint": (4.2, 4.2),
    "offsets": ((0.0, 0.3), (-0.26, -0.15), (0.26, -0.15)),
    "obstacle": (2.1, 2.8),
    "obstacle_radius": 0.6,
    "robot_radius": 0.05,
    "settle_time": 4.0,
}
"""The Fig. 3 scenario: from O in a line to the triangle at the waypoint past a disc."""


def _xy(p: Sequence[float]) -> tuple[float, float]:
    return (p[0], p[1])


def plot_waypoint(positions: np.ndarray, obstacle_center: Sequence[float],
                  obstacle_radius: float, waypoint: Sequence[float], waypoint_radius: float,
                  path: str | Path, *, times: np.ndarray | None = None,
                  robot_radius: float = 0.05, settle_time: float | None = None,
                  snapshots: int = 4, title: str | None = None,
                  certified: float | None = None) -> Path:
    """Fig. 3: robot trajectories (solid), the formation (dotted) at a few instants, the
    red round obstacle, the green waypoint region, the start O and the waypoint."""
    x = np.asarray(positions, dtype=float)
    fig = new_figure(5.6, 5.2)
    ax = fig.add_subplot(1, 1, 1)
    ax.add_patch(Circle(_xy(obstacle_center), obstacle_radius, facecolor=OBSTACLE_COLOR,
                        alpha=0.85, edgecolor="none", zorder=1))
    ax.add_patch(Circle(_xy(waypoint), waypoint_radius, facecolor=WAYPOINT_COLOR,
                        alpha=0.45, edgecolor=WAYPOINT_COLOR, zorder=1))
    draw_trajectories(ax, x, lw=1.6)
    picks = sorted({int(round(v)) for v in np.linspace(0, len(x) - 1, max(2, snapshots))})
    for k in picks:
        draw_swarm(ax, x[k], robot_radius, alpha=0.5 if k not in (0, len(x) - 1) else 1.0)
    start = x[0].mean(axis=0)
    ax.plot(*start, "ko", ms=7, zorder=3)  # under the robots' discs
    ax.annotate("O", start, xytext=(-4, -6), textcoords="offset points", fontsize=11,
                ha="right", va="top")
    ax.plot(*waypoint, "k^", ms=6, zorder=3)
    top = float(x[-1, :, 1].max()) + robot_radius
    ax.annotate("Waypoint", (waypoint[0], max(top, waypoint[1] + waypoint_radius)),
                xytext=(0, 6), textcoords="offset points", ha="center", va="bottom",
                fontsize=10)
    ax.annotate("Obstacle", _xy(obstacle_center), ha="center", va="center", fontsize=10,
                color="white", fontweight="bold")
    pad = 0.3
    lo = np.minimum(x.reshape(-1, 2).min(axis=0),
                    np.minimum(np.asarray(obstacle_center) - obstacle_radius,
                               np.asarray(waypoint) - waypoint_radius)) - pad
    hi = np.maximum(x.reshape(-1, 2).max(axis=0),
                    np.maximum(np.asarray(obstacle_center) + obstacle_radius,
                               np.asarray(waypoint) + waypoint_radius)) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1] + 0.3)  # room for the "Waypoint" label
    ax.set_aspect("equal")
    ax.grid(True, color="#dddddd", lw=0.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    handles = [*robot_handles(x.shape[1]), formation_handle(),
               Patch(facecolor=OBSTACLE_COLOR, label="obstacle"),
               Patch(facecolor=WAYPOINT_COLOR, alpha=0.45, label="waypoint region")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8,
              frameon=False)
    ax.set_title(title if title is not None else _waypoint_title(times, settle_time, certified),
                 fontsize=10)
    return save_png(fig, path)


def _waypoint_title(times: np.ndarray | None, settle_time: float | None,
                    certified: float | None = None) -> str:
    title = "one waypoint in fixed time"
    if times is not None and len(times):
        title += f": {float(times[-1] - times[0]):.2f} s"
        if settle_time is not None:
            title += f" (T_ud = {settle_time:g} s)"
    if certified is not None:
        title += f", {100.0 * certified:.0f} % of the control steps certified"
    return title


class Fig3Run(NamedTuple):
    times: np.ndarray
    """(T,) seconds; sample k + 1 follows control step k."""
    positions: np.ndarray
    """(T, r, 2)."""
    reached: bool
    certified: np.ndarray
    """(T - 1,) per control step: under the fixed-time certificate (QP with delta1 <= 0)."""
    delta1: np.ndarray
    """(T - 1,) the QP's delta1 per control step [1/s]."""
    params: QpParams
    """The parameters simulated."""

    @property
    def uncertified_until(self) -> float:
        """End of the last control step outside the certificate (0: there is none)."""
        steps = np.flatnonzero(~self.certified)
        return float(self.times[steps[-1] + 1]) if len(steps) else 0.0


def fig3_params(**params: Any) -> QpParams:
    """The QpParams of the Fig. 3 scenario; `params` override fields."""
    sc = FIG3
    settings: dict[str, Any] = dict(robots=3, max_speed=5.0, separation=0.3,
                                    radius=sc["robot_radius"], settle_time=sc["settle_time"],
                                    ellipses=1)
    settings.update(params)
    return QpParams(**settings)


def fig3_trajectory(dt: float = 0.02, horizon: float = 6.0,
                    start: Sequence[float] | None = None, **params: Any) -> Fig3Run:
    """Simulate Fig. 3 with the refinement QP (`controller.qp.FormationQp`, one ellipse
    slot for the obstacle) from O (or `start`, the centroid); `params` override QpParams
    fields."""
    from swarmspec.controller.qp import FormationQp, disc_obstacle, reached

    sc = FIG3
    p = fig3_params(**params)
    qp = FormationQp(p)
    offsets = np.asarray(sc["offsets"])
    x = np.asarray(sc["start"] if start is None else start) + np.asarray(sc["start_offsets"])
    ellipse = [disc_obstacle(sc["obstacle"], sc["obstacle_radius"], sc["robot_radius"])]
    times, traj, certified, delta1 = [0.0], [x.copy()], [], []
    done = False
    for k in range(int(round(horizon / dt))):
        if reached(x, sc["waypoint"], offsets, p.goal_tolerance, p.formation_tolerance):
            done = True
            break
        result = qp.solve(x, sc["waypoint"], offsets, ellipses=ellipse)
        certified.append(bool(result.certified))
        delta1.append(float(result.delta1))
        x = x + dt * result.u
        times.append((k + 1) * dt)
        traj.append(x.copy())
    return Fig3Run(np.asarray(times), np.asarray(traj), done,
                   np.asarray(certified, dtype=bool), np.asarray(delta1), p)


def certified_distance(params: QpParams, speed: float | None = None) -> float:
    """The largest distance from which a straight move can stay under the certificate
    (`abstraction.timing.certificate_time` at most settle_time), by bisection [m]."""
    from swarmspec.abstraction.timing import certificate_time

    lo, hi = float(params.goal_tolerance), float(params.goal_tolerance) + 1.0
    while certificate_time(params, hi, speed) <= params.settle_time:
        lo, hi = hi, 2.0 * hi
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if certificate_time(params, mid, speed) <= params.settle_time \
            else (lo, mid)
    return lo


def fig3_report(run: Fig3Run) -> str:
    """The certified-timing report of a Fig. 3 run, one paragraph."""
    sc = FIG3
    steps = len(run.certified)
    share = 100.0 * float(run.certified.sum()) / max(steps, 1)
    arrival = (f"reached the waypoint in {run.times[-1]:.2f} s" if run.reached
               else f"did not reach the waypoint in {run.times[-1]:.2f} s")
    distance = float(np.linalg.norm(np.asarray(sc["waypoint"]) - run.positions[0].mean(axis=0)))
    text = (f"{arrival} (T_ud = {run.params.settle_time:g} s); {int(run.certified.sum())} of "
            f"{steps} control steps certified ({share:.0f} %)")
    if share < 100.0:
        text += (f", uncertified until t = {run.uncertified_until:.2f} s (delta1 up to "
                 f"{float(run.delta1.max()):.2f} /s)")
    text += (f"; the start is {distance:.2f} m from the waypoint, the certificate can hold "
             f"only within {certified_distance(run.params):.2f} m of it")
    return text


def plot_fig3(path: str | Path, run: Fig3Run | None = None) -> Path:
    """Fig. 3 from `fig3_trajectory` (needs casadi)."""
    run = fig3_trajectory() if run is None else run
    sc = FIG3
    return plot_waypoint(run.positions, sc["obstacle"], sc["obstacle_radius"], sc["waypoint"],
                         0.15, path, times=run.times, robot_radius=sc["robot_radius"],
                         settle_time=sc["settle_time"],
                         certified=float(run.certified.mean()) if len(run.certified) else 1.0)
