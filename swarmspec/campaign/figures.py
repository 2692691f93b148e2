"""The campaign's figures (matplotlib, Agg backend, PNG):

  * `distributions.png`: per mission, histograms of the runs' minimum separation,
    minimum obstacle clearance and move times, one outline per perturbation point, with
    the mission's limits as dashed lines;
  * `failure_rate.png`: for every perturbation given several levels, the share of failing
    runs against the level, for any check (solid) and for the barrier functions' checks
    (dashed), one colour per mission and setting of the other keys.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from swarmspec import files  # noqa: E402
from swarmspec.campaign.perturb import KEYS, PERTURBATIONS, exact  # noqa: E402
from swarmspec.campaign.summary import Group  # noqa: E402

Line = Mapping[str, Any]

PANELS = (("min_separation", "minimum separation [m]", "separation"),
          ("min_clearance", "minimum obstacle clearance [m]", None),
          ("move_times_s", "move time [s]", "settle_time_s"))
"""Histogram panels: field, axis label, the line field holding its limit."""


def _values(lines: Sequence[Line], field: str) -> np.ndarray:
    values: list[float] = []
    for line in lines:
        value = line.get(field)
        if isinstance(value, list):
            values.extend(value)
        elif value is not None:
            values.append(value)
    return np.asarray(values, dtype=float)


def _bins(values: np.ndarray) -> np.ndarray:
    """30 bins over every point's values (one shared scale), widened when they all agree."""
    if not len(values):
        return np.linspace(0.0, 1.0, 31)
    low, high = float(values.min()), float(values.max())
    pad = max(1e-4, 0.02 * (high - low))
    return np.linspace(low - pad, high + pad, 31)


def distributions(lines: Sequence[Line], groups: Sequence[Group], path: Path) -> Path:
    missions = list(dict.fromkeys(g.file for g in groups))
    fig, axes = plt.subplots(len(missions), len(PANELS), squeeze=False,
                             figsize=(4.2 * len(PANELS), 3.2 * len(missions)))
    for row, file in zip(axes, missions, strict=True):
        mine = [g for g in groups if g.file == file]
        colors = plt.get_cmap("viridis")(np.linspace(0.0, 0.9, max(2, len(mine))))
        for ax, (field, label, limit) in zip(row, PANELS, strict=True):
            values = {g.point: _values([ln for ln in lines if ln["file"] == file
                                        and ln["point"] == g.point], field) for g in mine}
            every = np.concatenate([np.zeros(0), *values.values()])
            bins = _bins(every)
            for color, (point, v) in zip(colors, values.items(), strict=False):
                if len(v):
                    ax.hist(v, bins=bins, histtype="step", label=point, color=color)
            limit_value = next((ln.get(limit) for ln in lines if ln["file"] == file), None) \
                if limit else None
            ax.set_xlabel(label)
            if limit_value is not None:
                # a limit far from every value would squash the histogram: name it instead
                if len(every) and limit_value > bins[-1] + 2 * (bins[-1] - bins[0]):
                    ax.set_xlabel(f"{label}, limit {limit_value:g}")
                else:
                    ax.axvline(limit_value, color="k", linestyle="--", linewidth=1)
            ax.set_ylabel("count")
            ax.set_title(mine[0].mission, fontsize=9)
        row[0].legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
    return path


def failure_rate(groups: Sequence[Group], path: Path) -> Path | None:
    """None when no perturbation was given several levels."""
    varied = [k for k in KEYS if len({dict(g.levels).get(k) for g in groups}) > 1]
    if not varied:
        return None
    units = {p.key: p.unit for p in PERTURBATIONS}
    fig, axes = plt.subplots(1, len(varied), squeeze=False, figsize=(4.5 * len(varied), 3.4))
    for ax, key in zip(axes[0], varied, strict=True):
        nominal = 1.0 if key == "speed" else 0.0
        curves: dict[tuple[str, str], list[tuple[float, float, float]]] = {}
        for g in groups:
            levels = dict(g.levels)
            others = " ".join(f"{k}={exact(v)}" for k, v in g.levels if k != key)
            curves.setdefault((g.mission, others), []).append(
                (levels.get(key, nominal), g.failure_rate, g.unsafe_rate))
        for (mission, others), points in curves.items():
            xs, any_check, barrier = zip(*sorted(points), strict=True)
            name = f"{mission} {others}".strip()
            line, = ax.plot(xs, any_check, marker="o", label=f"{name}: any check")
            ax.plot(xs, barrier, marker="x", linestyle="--", color=line.get_color(),
                    label=f"{name}: separation/obstacles/boundary")
        ax.set_xlabel(f"{key} [{units[key]}]")
        ax.set_ylabel("failing runs")
        ax.set_ylim(-0.03, 1.03)
        ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)
    return path


def _save(fig: Figure, path: Path) -> None:
    """Write `fig` as a PNG, atomically (`swarmspec.files`), and close it."""
    try:
        with files.replacing(path) as fh:
            fig.savefig(fh, format="png", dpi=110)
    finally:
        plt.close(fig)


def figures(lines: Sequence[Line], groups: Sequence[Group], out: Path) -> list[Path]:
    """Write the figures into `out`; their paths."""
    paths = [distributions(lines, groups, out / "distributions.png")]
    rate = failure_rate(groups, out / "failure_rate.png")
    return paths + ([rate] if rate else [])
