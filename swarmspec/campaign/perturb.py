"""The perturbation models a campaign (and `simulate --perturb`) can switch on, and their grid.

`--perturb KEY=VALUE[,VALUE...]` names one perturbation and its level(s); a key given
several values (or a range `START:STOP:STEP`, both ends included) spans a grid, and
the campaign runs every point of the product of all keys' values. The physics of each
model is `swarmspec.simulation.disturbance`.
"""

from __future__ import annotations

import difflib
import itertools
import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from swarmspec.limits import MAX_GRID_POINTS
from swarmspec.simulation.disturbance import Disturbance, DisturbanceError

Levels = tuple[tuple[str, float], ...]
"""One grid point: (key, level) pairs in PERTURBATIONS order, nominal levels left out."""



class PerturbError(ValueError):
    """A --perturb option that cannot be read (the message says what to write instead)."""


@dataclass(frozen=True)
class Perturbation:
    key: str
    unit: str
    model: str


PERTURBATIONS = (
    Perturbation("noise", "m", "position measurement noise: the controller sees every "
                 "coordinate plus Gaussian noise of this standard deviation, drawn at each "
                 "control update; the monitor checks the true positions"),
    Perturbation("noise_disc", "m", "bounded position measurement noise: each robot's "
                 "measured position is off by a vector drawn uniformly in the disc of this "
                 "radius, at each control update (inside a declared position_noise when at "
                 "most it)"),
    Perturbation("actuation", "fraction", "multiplicative velocity noise: each command is "
                 "executed as u * (1 + e), e Gaussian with this standard deviation per robot "
                 "and axis, drawn with every command"),
    Perturbation("actuation_abs", "m/s", "additive velocity noise: each command is executed "
                 "plus Gaussian noise of this standard deviation per robot and axis, drawn "
                 "with every command"),
    Perturbation("rate", "Hz", "control rate: the controller runs this often and its last "
                 "command is held in between (zero-order hold); it must divide 1/dt"),
    Perturbation("lag", "s", "first-order actuator lag: the robots' velocity approaches the "
                 "command with this time constant (starting at rest)"),
    Perturbation("speed", "fraction of max_speed", "the robots' true top speed: faster "
                 "velocities are scaled down to it (1 = what the mission says)"),
)
KEYS = tuple(p.key for p in PERTURBATIONS)


def _number(key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise PerturbError(f"--perturb {key}=...: '{text}' is not a number") from None
    if not math.isfinite(value):
        raise PerturbError(f"--perturb {key}=...: '{text}' is not a finite number")
    return value


def _values(key: str, text: str) -> tuple[float, ...]:
    """The levels of one option's value: a list `a,b,c` or an inclusive range `a:b:step`."""
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise PerturbError(f"--perturb {key}={text}: a range is START:STOP:STEP, "
                               f"e.g. {key}=0:0.02:0.005")
        start, stop, step = (_number(key, p) for p in parts)
        if step <= 0 or stop < start:
            raise PerturbError(f"--perturb {key}={text}: a range needs STEP > 0 and "
                               "STOP >= START")
        # counted in floats first: a tiny step (1e-320) makes the quotient infinite, and
        # int() of it raised OverflowError
        levels = (stop - start) / step + 1.0 + 1e-9
        if not levels <= MAX_GRID_POINTS + 1:
            many = f"{math.floor(levels):,}" if math.isfinite(levels) else "too many"
            raise PerturbError(f"--perturb {key}={text}: {many} levels; at most "
                               f"{MAX_GRID_POINTS}: use a larger STEP")
        return tuple(round(start + i * step, 12) for i in range(math.floor(levels)))
    if not text:
        raise PerturbError(f"--perturb {key}=: give a level, e.g. {key}=0.01")
    return tuple(_number(key, p) for p in text.split(","))


def parse(options: Iterable[str]) -> dict[str, tuple[float, ...]]:
    """`KEY=VALUES` options -> key -> levels (duplicates removed, order kept)."""
    grid: dict[str, tuple[float, ...]] = {}
    for option in options:
        key, equals, text = option.partition("=")
        key = key.strip()
        if not equals:
            raise PerturbError(f"--perturb {option}: write KEY=VALUE, e.g. noise=0.01 "
                               f"(keys: {', '.join(KEYS)})")
        if key not in KEYS:
            close = difflib.get_close_matches(key, KEYS, n=1)
            hint = f"did you mean '{close[0]}'? " if close else ""
            raise PerturbError(f"--perturb {option}: unknown perturbation '{key}'; {hint}"
                               f"the perturbations are {', '.join(KEYS)}")
        if key in grid:
            raise PerturbError(f"--perturb {key} is given twice; list its levels in one "
                               f"option: {key}=a,b,c")
        grid[key] = tuple(dict.fromkeys(_values(key, text.strip())))
    return {k: grid[k] for k in KEYS if k in grid}


def points(grid: Mapping[str, Sequence[float]]) -> list[Levels]:
    """Every point of the grid (the product of the keys' levels), in a stable order."""
    keys = [k for k in KEYS if k in grid]
    count = size(grid)
    if count > MAX_GRID_POINTS:  # counted, not expanded: 3 keys x 1000 levels is 10^9
        raise PerturbError(f"the --perturb grid has {count:,} points ("
                           + " x ".join(f"{len(grid[k])} {k}" for k in keys)
                           + f"); at most {MAX_GRID_POINTS:,}: give fewer levels")
    return [normal(zip(keys, combo, strict=True))
            for combo in itertools.product(*(grid[k] for k in keys))]


def size(grid: Mapping[str, Sequence[float]]) -> int:
    """How many points the grid has, without expanding it."""
    return math.prod(len(levels) for levels in grid.values())


def normal(levels: Iterable[tuple[str, float]]) -> Levels:
    """Levels in KEYS order without the nominal ones: one spelling per physical setting."""
    given = dict(levels)
    nominal = Disturbance()
    return tuple((k, float(given[k])) for k in KEYS
                 if k in given and given[k] != getattr(nominal, k))


def disturbance(levels: Levels, seed: int) -> Disturbance:
    return Disturbance(**dict(levels), seed=seed)


def check(levels: Levels, dt: float) -> None:
    """Raise PerturbError when a level is out of range or the rate does not fit dt."""
    try:
        disturbance(levels, 0).check(dt)
    except DisturbanceError as exc:
        raise PerturbError(f"--perturb {label(levels)}: {exc}") from None


def label(levels: Levels) -> str:
    """`noise=0.01 rate=50`, or `nominal`: distinct levels always get distinct labels."""
    return " ".join(f"{k}={exact(v)}" for k, v in levels) or "nominal"


def exact(value: float) -> str:
    """`value` as `:g` writes it (50, 0.01) when that reads back as `value`, else in full:
    `:g` keeps 6 digits, so 0.1000001 and 0.1000002 both read 0.1, and the summary, which
    groups runs by label, merged their runs into one point."""
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


def cli_args(levels: Levels) -> list[str]:
    """The `--perturb` options that reproduce a point with `swarmspec simulate`."""
    return [a for k, v in levels for a in ("--perturb", f"{k}={v!r}")]
