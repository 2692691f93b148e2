"""A campaign from start (or resume) to summary: plan, skip what is done, execute, record,
summarise, draw."""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmspec import files
from swarmspec.campaign import perturb, store
from swarmspec.campaign.execute import Executor
from swarmspec.campaign.spec import RunSpec, Target, plan
from swarmspec.campaign.summary import Group, render, summarize
from swarmspec.simulation.plants import IDEAL, PlantSpec

SUMMARY_JSON, SUMMARY_TEXT = "summary.json", "summary.txt"


@dataclass(frozen=True)
class Campaign:
    """Every mission, `runs` seeds from `seed`, at every point of the perturbation grid."""

    targets: tuple[Target, ...]
    runs: int
    seed: int
    duration: float
    dt: float
    grid: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    plant: PlantSpec = IDEAL

    @property
    def points(self) -> list[perturb.Levels]:
        return perturb.points(self.grid)

    def specs(self) -> list[RunSpec]:
        return plan(self.targets, self.points, self.runs, self.seed, duration=self.duration,
                    dt=self.dt, plant=self.plant)

    def header(self) -> dict[str, Any]:
        return store.header(self.targets, runs=self.runs, seed=self.seed,
                            duration=self.duration, dt=self.dt, grid=self.grid,
                            plant=self.plant.to_json())

    def order(self) -> list[tuple[str, str]]:
        """(file, point) of every group, in the summary's order."""
        return [(t.file, perturb.label(p)) for t in self.targets for p in self.points]


@dataclass(frozen=True)
class Outcome:
    out: Path
    total: int
    resumed: int
    """Runs already recorded when the campaign (re)started."""
    ran: int
    wall_s: float
    where: str
    groups: tuple[Group, ...]
    figures: tuple[Path, ...]

    @property
    def ok(self) -> bool:
        return all(g.clean == g.runs for g in self.groups)


def run(campaign: Campaign, out: Path, executor: Executor, *, resume: bool = False,
        progress: Callable[[int, int], None] | None = None,
        draw: bool = True, tell: Callable[[str], None] | None = None) -> Outcome:
    """Run what is not yet in `out/runs.jsonl`, appending each line as its run finishes;
    `progress(done, total)` is told at the start and after every run, `tell` what a
    resume finds."""
    specs = campaign.specs()
    start = time.perf_counter()
    with store.Store(out, campaign.header(), resume=resume) as record:
        planned = {store.spec_key(campaign.targets, s) for s in specs}
        todo = [s for s in specs if store.spec_key(campaign.targets, s) not in record.done]
        resumed, where = len(specs) - len(todo), "nothing left to run"
        if resume and tell is not None:
            tell(_resuming(record, len(specs), len(todo), len(record.done - planned)))
        if progress is not None:
            progress(resumed, len(specs))
        if todo:
            with executor:
                where = executor.description
                for count, line in enumerate(executor.stream(campaign.targets, todo), 1):
                    record.append(line)
                    if progress is not None:
                        progress(resumed + count, len(specs))
        lines = list({store.line_key(ln): ln for ln in record.results
                      if store.line_key(ln) in planned}.values())
    groups = tuple(summarize(lines, campaign.order()))
    write_summary(out, groups)
    figures: tuple[Path, ...] = ()
    if draw:
        from swarmspec.campaign.figures import figures as draw_figures

        figures = tuple(draw_figures(lines, groups, out))
    # figures of an earlier pass (drawn then, not now) must not sit beside this summary
    files.keep_only(out, [out / store.FILE, out / SUMMARY_JSON, out / SUMMARY_TEXT, *figures])
    return Outcome(out, len(specs), resumed, len(todo), time.perf_counter() - start, where,
                   groups, figures)


def _resuming(record: store.Store, total: int, todo: int, outside: int) -> str:
    """What --resume does, in one line."""
    changed = f" ({'; '.join(record.changed)})" if record.changed else ""
    text = (f"resuming {record.path}{changed}: {total - todo} of {total} run(s) recorded, "
            f"{todo} to run")
    if outside:
        text += (f"; {outside} recorded run(s) are not part of this campaign: kept in the "
                 "record, left out of the summary")
    return text


def write_summary(out: Path, groups: Sequence[Group]) -> None:
    out.mkdir(parents=True, exist_ok=True)
    files.write_text(out / SUMMARY_JSON, json.dumps([g.to_json() for g in groups], indent=1,
                                                    sort_keys=True) + "\n")
    files.write_text(out / SUMMARY_TEXT, render(groups, commands=len(max(
        (g.reproduce for g in groups), key=len, default=()))) + "\n")
