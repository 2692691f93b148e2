"""What a campaign runs: its missions (with their compiled modules), the runs, their seeds.

Run `index` of a campaign seeded `seed` gets the seed `run_seed(seed, index)` — the
same for every mission and every point of the perturbation grid, so two points differ
only in the disturbance (common random numbers), and `swarmspec simulate --seed` with
that seed and the point's `--perturb` options repeats the run alone.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from swarmspec.campaign.perturb import Levels
from swarmspec.limits import MAX_CAMPAIGN_RUNS
from swarmspec.mission import Mission
from swarmspec.simulation.plants import IDEAL, PlantSpec


class PlanError(ValueError):
    """A campaign too large to plan (the message says what to make smaller)."""


@dataclass(frozen=True)
class Target:
    """One mission of a campaign and the text of its compiled controller module."""

    mission: Mission
    file: str
    """The mission's path as the user gave it (for the commands the summary prints)."""
    module_name: str
    module_text: str

    @functools.cached_property
    def module_sha256(self) -> str:
        return hashlib.sha256(self.module_text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run: which mission, which perturbation point, which seed."""

    mission: int
    """Index into the campaign's targets."""
    levels: Levels
    index: int
    seed: int
    duration: float
    dt: float
    plant: PlantSpec = IDEAL


def planned_runs(missions: int, points: int, runs: int) -> int:
    """How many runs a campaign of this shape plans: a PlanError past MAX_CAMPAIGN_RUNS,
    asked before any run is planned (a million runs on a grid ran out of memory)."""
    total = missions * points * runs
    if total > MAX_CAMPAIGN_RUNS:
        raise PlanError(f"{missions} mission(s) x {points:,} perturbation point(s) x "
                        f"{runs:,} run(s) = {total:,} runs; a campaign plans at most "
                        f"{MAX_CAMPAIGN_RUNS:,}: lower --runs or give fewer --perturb levels "
                        "(or split the campaign into several --out folders)")
    return total


def run_seed(seed: int, index: int) -> int:
    """The seed of run `index`: independent streams per run (numpy's SeedSequence)."""
    state = np.random.SeedSequence([seed, index]).generate_state(1, dtype=np.uint32)
    return int(state[0])


def plan(targets: Sequence[Target], grid_points: Sequence[Levels], runs: int, seed: int, *,
         duration: float, dt: float, plant: PlantSpec = IDEAL) -> list[RunSpec]:
    """Every run, mission by mission, point by point, in run order (all on `plant`)."""
    planned_runs(len(targets), len(grid_points), runs)
    seeds = [run_seed(seed, i) for i in range(runs)]
    return [RunSpec(m, levels, i, seeds[i], duration, dt, plant)
            for m in range(len(targets)) for levels in grid_points for i in range(runs)]
