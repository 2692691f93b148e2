"""Disturbances a real swarm meets and the controller's model does not have.

A `Disturbance` is a plain value (levels plus a seed). `Disturbance.plant` puts it
between the generated controller and the simulated robots:

  * the controller sees positions with measurement noise, drawn at every control update:
    `noise` (m, Gaussian per coordinate, unbounded) and `noise_disc` (m, each robot's
    error uniform in the disc of that radius: bounded, like a declared `position_noise`);
  * it runs on its own clock (`rate`, Hz): between updates its last command is held
    (zero-order hold), and it reads the environment's inputs only at updates;
  * the robots execute each command with a random gain and offset (`actuation`,
    relative; `actuation_abs`, m/s; both Gaussian per robot and axis, drawn afresh with
    every command), through a first-order actuator lag (`lag`, s), and no faster than
    their true top speed (`speed`, a fraction of the mission's max_speed).

The simulator's nominal loop (`x += dt * u`) is the all-zero disturbance; `simulate`
does not build a plant for it, so nominal runs are bit-for-bit what they were.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from swarmspec.formula import Value
from swarmspec.simulation.contract import SwarmController

_RNG_TAG = 0x5EED
"""Mixed into the seed so the plant's noise is independent of the environment's choices."""


class DisturbanceError(ValueError):
    """A disturbance level out of range, or a control rate the time step cannot realise."""


@dataclass(frozen=True)
class Disturbance:
    """Levels of each perturbation (0 or 1.0 for `speed`: none) and the seed of its noise."""

    noise: float = 0.0
    noise_disc: float = 0.0
    """Radius of the disc each measured position's error is drawn from, uniformly."""
    actuation: float = 0.0
    actuation_abs: float = 0.0
    rate: float = 0.0
    """Control rate in Hz; 0: the controller runs at every simulation step."""
    lag: float = 0.0
    speed: float = 1.0
    seed: int = 0

    def levels(self) -> dict[str, float]:
        """The perturbation levels that differ from nominal, by name (no seed)."""
        nominal = Disturbance()
        return {f.name: getattr(self, f.name) for f in fields(self)
                if f.name != "seed" and getattr(self, f.name) != getattr(nominal, f.name)}

    @property
    def is_nominal(self) -> bool:
        return not self.levels()

    def check(self, dt: float) -> None:
        """Raise DisturbanceError unless every level is in range for time step `dt`."""
        for name in ("noise", "noise_disc", "actuation", "actuation_abs", "lag", "rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise DisturbanceError(f"{name} must be a number >= 0; got {value:g}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise DisturbanceError(f"speed must be a number > 0 (a fraction of max_speed); "
                                   f"got {self.speed:g}")
        if self.rate:
            self.hold_steps(dt)

    def hold_steps(self, dt: float) -> int:
        """Simulation steps per control update (1 without a `rate`)."""
        if not self.rate:
            return 1
        steps = 1.0 / (self.rate * dt)
        if steps < 1 - 1e-9 or abs(steps - round(steps)) > 1e-6:
            fastest = 1.0 / dt
            raise DisturbanceError(
                f"rate {self.rate:g} Hz is not a whole number of dt = {dt:g} s steps; use "
                f"{fastest:g} Hz divided by a whole number ({fastest / 2:g}, {fastest / 4:g}, "
                f"{fastest / 10:g} Hz, ...) or a smaller --dt")
        return int(round(steps))

    def plant(self, controller: SwarmController, dt: float, max_speed: float) -> Plant:
        self.check(dt)
        return Plant(self, controller, dt, max_speed)


class Plant:
    """The disturbed loop around one controller: what it sees, when it runs, how robots move."""

    def __init__(self, disturbance: Disturbance, controller: SwarmController, dt: float,
                 max_speed: float) -> None:
        self.disturbance = disturbance
        self.dt = dt
        self.top_speed = disturbance.speed * max_speed
        self._rng = np.random.default_rng([disturbance.seed, _RNG_TAG])
        self._lag = 1.0 - math.exp(-dt / disturbance.lag) if disturbance.lag > 0 else 1.0
        self._velocity: np.ndarray | None = None
        self._executed: np.ndarray | None = None
        self.controller = _SampledController(controller, self)

    def measure(self, x: np.ndarray) -> np.ndarray:
        """Positions as the controller's sensors report them."""
        d = self.disturbance
        seen = x
        if d.noise:
            seen = seen + self._rng.normal(0.0, d.noise, x.shape)
        if d.noise_disc:
            seen = seen + disc_errors(self._rng, d.noise_disc, x.shape[0])
        return np.asarray(seen)

    def command(self, u: np.ndarray) -> None:
        """A new command from the controller: the velocity the actuators will try to give."""
        d = self.disturbance
        executed = u
        if d.actuation:
            executed = executed * (1.0 + self._rng.normal(0.0, d.actuation, u.shape))
        if d.actuation_abs:
            executed = executed + self._rng.normal(0.0, d.actuation_abs, u.shape)
        self._executed = executed

    def move(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Positions one step on, under the last command (held), the lag and the top speed."""
        v = u if self._executed is None else self._executed
        if self.disturbance.lag > 0:
            # the robots start at rest: with a lag a command is approached, not taken at once
            before = np.zeros_like(v) if self._velocity is None else self._velocity
            v = before + self._lag * (v - before)
        speed = np.linalg.norm(v, axis=1)
        too_fast = speed > self.top_speed
        if np.any(too_fast):
            v = v.copy()
            v[too_fast] *= (self.top_speed / speed[too_fast])[:, None]
        self._velocity = v
        return np.asarray(x + self.dt * v)


def disc_errors(rng: np.random.Generator, radius: float, robots: int) -> np.ndarray:
    """One error per robot, uniform in the disc of `radius` (area-uniform: the distance is
    radius * sqrt(U), not radius * U, which would crowd the errors near the centre)."""
    distance = radius * np.sqrt(rng.random(robots))
    angle = rng.uniform(0.0, 2.0 * np.pi, robots)
    return np.stack([distance * np.cos(angle), distance * np.sin(angle)], axis=1)


class _SampledController:
    """The controller as the disturbed loop sees it: noisy positions, its own clock.

    Between control updates `at_target` is False (the inputs are read only at updates) and
    `step` returns the command being held. Every other attribute is the controller's own.
    """

    def __init__(self, controller: SwarmController, plant: Plant) -> None:
        self._controller = controller
        self._plant = plant
        self._every = plant.disturbance.hold_steps(plant.dt)
        self._sample = 0
        self._seen: np.ndarray | None = None
        self._held: np.ndarray | None = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._controller, name)

    def _updating(self) -> bool:
        return self._sample % self._every == 0

    def _positions(self, x: np.ndarray) -> np.ndarray:
        if self._seen is None:  # one measurement per update, shared by at_target and step
            self._seen = self._plant.measure(np.asarray(x, dtype=float))
        return self._seen

    def at_target(self, positions: object) -> bool:
        if not self._updating():
            return False
        return bool(self._controller.at_target(self._positions(np.asarray(positions))))

    def step(self, positions: object, inputs: Mapping[str, Value]) -> np.ndarray:
        if self._updating() or self._held is None:
            self._held = self._controller.step(self._positions(np.asarray(positions)), inputs)
            self._plant.command(self._held)
        self._sample += 1
        self._seen = None
        assert self._held is not None
        return self._held
