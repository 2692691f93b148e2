"""The plants a closed loop flies on: how the robots execute the velocities they are given.

The generated controller assumes single integrators that take a commanded velocity at once.
A plant is what the robots really do with it:

  * `ideal`: x += dt u, the controller's own model (the runs of every earlier swarmspec, bit
    for bit);
  * `lag`: a first-order velocity lag v' = (u - v) / tau, integrated exactly over each step
    with u held (the model `velocity_lag` declares; tau from the mission, or `--lag`);
  * `crazyflie`: each robot a Crazyflie 2.x on crazyflow's MuJoCo/JAX model, its velocity
    sent to the drone's state controller (`crazyflie.py`; the extra `swarmspec[crazyflie]`).

A plant declares its speed envelope: how far above max_speed its robots' actual speed may
go while every command stays within max_speed (0 for `ideal` and `lag`: a lag's velocity is
a convex combination of the commands; the Crazyflie's attitude loop overshoots, by a bound
measured on the model). The monitor holds the commands to max_speed exactly and the actual
motion to the envelope (`monitor.physical.check_motion`); the run record carries both
velocities and the envelope (`record.PlantInfo`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmspec.mission import Mission
from swarmspec.record import PlantInfo
from swarmspec.simulation.contract import Plant as Plant
from swarmspec.simulation.contract import PlantError as PlantError

PLANTS = ("ideal", "lag", "crazyflie")


@dataclass(frozen=True)
class PlantSpec:
    """Which plant a run flies on, as a plain value (a command's option, a campaign's run)."""

    name: str = "ideal"
    lag: float | None = None
    """tau of the `lag` plant, in s; None: the mission's `velocity_lag`."""

    def problem(self, dt: float, mission: Mission | None = None) -> str | None:
        """Why this plant cannot fly runs at step `dt` (of `mission`, if given; None: it
        can); asked before any work."""
        if self.name not in PLANTS:
            return f"unknown plant '{self.name}'; the plants are: {', '.join(PLANTS)}"
        if self.lag is not None and self.name != "lag":
            return f"--lag is the time constant of --plant lag, not of --plant {self.name}"
        if self.name == "lag" and mission is not None:
            tau = self.tau(mission)
            if not (math.isfinite(tau) and tau > 0):
                return ("--plant lag needs a time constant > 0: declare `velocity_lag` in the "
                        f"swarm block of {mission.file} or give --lag SECONDS")
        if self.name == "crazyflie":
            from swarmspec.simulation import crazyflie

            return crazyflie.problem(dt)
        return None

    def to_json(self) -> dict[str, object] | None:
        """The plant as a campaign records it (None: the ideal plant, which records do not
        name, so they read as before plants existed)."""
        if self == IDEAL:
            return None
        return {"name": self.name, **({} if self.lag is None else {"lag": self.lag})}

    def cli_args(self) -> list[str]:
        """The `swarmspec simulate` options that fly this plant."""
        if self == IDEAL:
            return []
        return ["--plant", self.name, *([] if self.lag is None else ["--lag", repr(self.lag)])]

    def tau(self, mission: Mission) -> float:
        """The `lag` plant's time constant for `mission`."""
        if self.lag is not None:
            return self.lag
        return mission.params.velocity_lag

    def build(self, mission: Mission, dt: float) -> Plant:
        """The plant for one run of `mission` at step `dt` (a PlantError if it cannot fly)."""
        problem = self.problem(dt, mission)
        if problem is not None:
            raise PlantError(problem)
        if self.name == "lag":
            return LagPlant(self.tau(mission), dt)
        if self.name == "crazyflie":
            from swarmspec.simulation import crazyflie

            return crazyflie.CrazyfliePlant(mission.params.robots, dt)
        return IdealPlant(dt)


IDEAL = PlantSpec()


@dataclass(frozen=True)
class IdealPlant:
    """Single integrators: the robots take the commanded velocity at once."""

    dt: float
    info: PlantInfo = PlantInfo()

    def start(self, positions: np.ndarray) -> np.ndarray:
        return positions

    def move(self, positions: np.ndarray, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return positions + self.dt * command, command

    def close(self) -> None:
        return None


class LagPlant:
    """v' = (u - v) / tau with u held over a step, solved exactly (no integration error):
    v(t + h) = u + (v - u) e^(-h/tau), x(t + h) = x + h u + tau (1 - e^(-h/tau)) (v - u)."""

    def __init__(self, tau: float, dt: float) -> None:
        self.dt = dt
        self.info = PlantInfo("lag", parameters=(("tau_s", tau),))
        self._decay = math.exp(-dt / tau)
        self._drift = -tau * math.expm1(-dt / tau)  # tau (1 - e^(-dt/tau)), exact for small dt
        self._velocity: np.ndarray | None = None

    def start(self, positions: np.ndarray) -> np.ndarray:
        self._velocity = np.zeros_like(positions, dtype=float)
        return positions

    def move(self, positions: np.ndarray, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        assert self._velocity is not None, "start the plant first"
        before = self._velocity
        gap = before - command
        self._velocity = command + self._decay * gap
        return positions + self.dt * command + self._drift * gap, before

    def close(self) -> None:
        return None
