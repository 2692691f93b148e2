"""The campaign's summary: per mission and perturbation point, how many runs were clean, how
the others failed, the worst margins with the seed that produced them, and the command
that repeats each failing run alone."""

from __future__ import annotations

import shlex
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from swarmspec.campaign.perturb import Levels, cli_args, exact, normal
from swarmspec.simulation.plants import PlantSpec

Line = Mapping[str, Any]

BARRIER_CHECKS = ("separation", "obstacles", "boundary")
"""The monitor checks of what the barrier functions promise."""

MARGINS = (("min_separation", "min separation", "m"), ("min_clearance", "min clearance", "m"),
           ("settle_margin_s", "settle margin", "s"))
"""The margins the summary reports, each at its worst (lowest) run: field, name, unit."""


@dataclass(frozen=True)
class Worst:
    value: float
    run: int
    seed: int


@dataclass(frozen=True)
class Group:
    """The runs of one mission at one perturbation point."""

    mission: str
    file: str
    point: str
    levels: Levels
    runs: int
    clean: int
    failing: int
    errors: int
    failures: dict[str, int]
    """Failing runs by the monitor check that failed (a run can count for several)."""
    unsafe: int
    """Runs that broke a barrier function's promise (a check of BARRIER_CHECKS failed)."""
    worst: dict[str, Worst]
    qp_failures: int
    certified_share: float | None
    reproduce: tuple[str, ...]
    """`swarmspec simulate` commands of the failing runs, in run order."""

    @property
    def failure_rate(self) -> float:
        return (self.failing + self.errors) / self.runs if self.runs else 0.0

    @property
    def unsafe_rate(self) -> float:
        return self.unsafe / self.runs if self.runs else 0.0

    def to_json(self) -> dict[str, Any]:
        return {"mission": self.mission, "file": self.file, "point": self.point,
                "perturbation": dict(self.levels), "runs": self.runs, "clean": self.clean,
                "failing": self.failing, "errors": self.errors, "failures": self.failures,
                "unsafe": self.unsafe,
                "worst": {k: {"value": w.value, "run": w.run, "seed": w.seed}
                          for k, w in self.worst.items()},
                "qp_failures": self.qp_failures, "certified_share": self.certified_share,
                "reproduce": list(self.reproduce)}


def _plant_args(plant: object) -> list[str]:
    """The options that fly a run line's plant (none for the ideal plant, never recorded)."""
    if not isinstance(plant, dict):
        return []
    lag = plant.get("lag")
    return PlantSpec(str(plant.get("name")), float(lag) if lag is not None else None).cli_args()


def reproduce(line: Line) -> str:
    """The command that repeats this run alone."""
    levels = normal(line["perturbation"].items())
    words = ["swarmspec", "simulate", line["file"], "--seed", str(line["seed"]),
             "--duration", exact(line["duration_s"]), "--dt", exact(line["dt_s"]),
             *cli_args(levels), *_plant_args(line.get("plant"))]
    return shlex.join(words)


def _worst(lines: Sequence[Line]) -> dict[str, Worst]:
    worst = {}
    for field, _, _ in MARGINS:
        measured = [(line[field], line["run"], line["seed"]) for line in lines
                    if line.get(field) is not None]
        if measured:
            worst[field] = Worst(*min(measured))
    return worst


def group(lines: Sequence[Line]) -> Group:
    """Summarise the lines of one mission and point (all share mission, file and point)."""
    lines = sorted(lines, key=lambda line: line["run"])
    first = lines[0]
    failing = [line for line in lines if line["verdict"] != "pass"]
    failures: dict[str, int] = {}
    for line in failing:
        for kind in line.get("failures", {}):
            failures[kind] = failures.get(kind, 0) + 1
    shares = [line["certified_share"] for line in lines if line.get("certified_share")
              is not None]
    return Group(
        mission=first["mission"], file=first["file"], point=first["point"],
        levels=normal(first["perturbation"].items()), runs=len(lines),
        clean=len(lines) - len(failing),
        failing=sum(1 for line in failing if line["verdict"] == "fail"),
        errors=sum(1 for line in failing if line["verdict"] == "error"),
        failures=dict(sorted(failures.items())),
        unsafe=sum(1 for line in failing if set(line.get("failures", {})) & set(BARRIER_CHECKS)),
        worst=_worst(lines),
        qp_failures=sum(int(line.get("qp_failures", 0)) for line in lines),
        certified_share=sum(shares) / len(shares) if shares else None,
        reproduce=tuple(reproduce(line) for line in failing))


def summarize(lines: Sequence[Line], order: Sequence[tuple[str, str]]) -> list[Group]:
    """One group per (file, point) in `order` that has lines."""
    by: dict[tuple[str, str], list[Line]] = {}
    for line in lines:
        by.setdefault((line["file"], line["point"]), []).append(line)
    return [group(by[key]) for key in order if key in by]


def _cell(worst: Worst | None) -> str:
    return "-" if worst is None else f"{worst.value:.4f} ({worst.seed})"


def _row(g: Group) -> list[str]:
    kinds = ", ".join(f"{k} {n}" for k, n in g.failures.items())
    if g.errors:
        kinds = ", ".join(p for p in (kinds, f"error {g.errors}") if p)
    share = "-" if g.certified_share is None else f"{g.certified_share:.1%}"
    return [g.mission, g.point, str(g.runs), str(g.clean), kinds or "-",
            *(_cell(g.worst.get(field)) for field, _, _ in MARGINS), str(g.qp_failures),
            share]


def render(groups: Sequence[Group], commands: int = 3) -> str:
    """The table (worst margins with the seed of their run), then up to `commands`
    commands per group that repeat a failing run alone."""
    header = ["mission", "perturbation", "runs", "clean", "failing runs by check",
              *(f"worst {name} {unit} (seed)" for _, name, unit in MARGINS), "QP fails",
              "certified"]
    rows = [header, *(_row(g) for g in groups)]
    widths = [max(len(r[c]) for r in rows) for c in range(len(header))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(r, widths, strict=True)).rstrip()
             for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    for g in groups:
        if g.reproduce:
            lines.append("")
            lines.append(f"{g.mission}, {g.point}: {len(g.reproduce)} failing run(s); "
                         "repeat one alone with")
            lines.extend(f"  {command}" for command in g.reproduce[:commands])
            if len(g.reproduce) > commands:
                lines.append(f"  ... and {len(g.reproduce) - commands} more in summary.json")
    return "\n".join(lines)
