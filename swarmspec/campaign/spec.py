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
from swarmspec.mission import Mission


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



def run_seed(seed: int, index: int) -> int:
    """The seed of run `index`: independent streams per run (numpy's SeedSequence)."""
    state = np.random.SeedSequence([seed, index]).generate_state(1, dtype=np.uint32)
    return int(state[0])


def plan(targets: Sequence[Target], grid_points: Sequence[Levels], runs: int, seed: int, *,
         duration: float, dt: float) -> list[RunSpec]:
    """Every run, mission by mission, point by point, in run order."""
    seeds = [run_seed(seed, i) for i in range(runs)]
    return [RunSpec(m, levels, i, seeds[i], duration, dt)
            for m in range(len(targets)) for levels in grid_points for i in range(runs)]
