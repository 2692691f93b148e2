"""Closed-loop simulation of a generated controller module.

The simulator drives the same artefact a user deploys: it imports the
compiled module, flies its commands on a plant (`plants.py`: single integrators
x += dt * u by default, a velocity lag, or a Crazyflie model), and feeds the
inputs from an environment that respects the mission's assumptions (a seeded
random one, or a scenario file). It records a `record.Run`, with the commanded
velocities and the ones the robots really had.
"""

from __future__ import annotations

import importlib.util
import random
import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Protocol, cast

import numpy as np

from swarmspec.formula import Value
from swarmspec.mission import Mission
from swarmspec.record import HELD, Letter, Run
from swarmspec.simulation.contract import ControllerModule, Inputs
from swarmspec.simulation.disturbance import Disturbance
from swarmspec.simulation.disturbance import Plant as Actuators
from swarmspec.simulation.plants import IDEAL, IdealPlant, Plant, PlantSpec
from swarmspec.simulation.scenario import ScenarioEnvironment as ScenarioEnvironment
from swarmspec.simulation.scenario import ScenarioError as ScenarioError
from swarmspec.simulation.scenario import load_scenario as load_scenario


class Environment(Protocol):
    def initial(self, admissible: Sequence[Inputs]) -> Inputs: ...

    def choose(self, time: float, current: Inputs, admissible: Sequence[Inputs]) -> Inputs: ...


@dataclass
class RandomEnvironment:
    """Picks admissible inputs at random; keeps the current ones with probability `stay`."""

    seed: int = 0
    stay: float = 0.8

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)

    def initial(self, admissible: Sequence[Inputs]) -> Inputs:
        return dict(self._rng.choice(list(admissible)))

    def choose(self, time: float, current: Inputs, admissible: Sequence[Inputs]) -> Inputs:
        if current in admissible and self._rng.random() < self.stay:
            return current
        return dict(self._rng.choice(list(admissible)))


def import_file(path: Path) -> ModuleType:
    """Import a Python file as a module (named after its path), with every name it has."""
    name = f"swarmspec_controller_{abs(hash(path.resolve()))}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def load_module(path: Path) -> ControllerModule:
    """Import a generated controller module from its file."""
    # the module imports nothing of swarmspec: its contract (`contract.py`) types it, here
    return cast(ControllerModule, import_file(path))


def propositions(mission: Mission, cell: tuple[int, int], formation: str,
                 inputs: Mapping[str, Value]) -> tuple[str, ...]:
    """Atomic propositions true in an abstract state under given inputs."""
    props = [*mission.regions_of(cell), formation]
    for i in mission.inputs:
        value = inputs[i.name]
        if i.is_bool:
            if value:
                props.append(i.name)
        else:
            props.append(f"{i.name}=={value}")
    return tuple(sorted(props))


@dataclass(frozen=True)
class _Actuated:
    """A plant behind the disturbance's actuators: the controller's commands reach it with
    their gain and offset noise, actuator lag and top speed (`disturbance.Plant.move`)."""

    body: Plant
    actuators: Actuators
    dt: float

    def move(self, positions: np.ndarray, command: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
        moved = self.actuators.move(positions, command)  # x + dt v, v the actuators' velocity
        executed = (moved - positions) / self.dt
        if isinstance(self.body, IdealPlant):
            return moved, executed  # the disturbed ideal loop, bit for bit
        return self.body.move(positions, executed)


def simulate(module: ControllerModule, mission: Mission, environment: Environment, *,
             duration: float, dt: float,
             progress: Callable[[float], None] | None = None,
             disturbance: Disturbance | None = None, plant: PlantSpec = IDEAL) -> Run:
    """Run the closed loop for `duration` seconds of simulated time on `plant` (under
    `disturbance`: the controller then sees and drives the robots through a
    `disturbance.Plant`); a `plants.PlantError` if the plant cannot fly it."""
    body = plant.build(mission, dt)
    try:
        return _closed_loop(module, mission, environment, body, duration=duration, dt=dt,
                            progress=progress, disturbance=disturbance)
    finally:
        body.close()


def _closed_loop(module: ControllerModule, mission: Mission, environment: Environment,
                 body: Plant, *, duration: float, dt: float,
                 progress: Callable[[float], None] | None,
                 disturbance: Disturbance | None) -> Run:
    ctl = module.Controller(on_assumption_violation="hold")
    move = body.move
    if disturbance is not None and not disturbance.is_nominal:
        actuators = disturbance.plant(ctl, dt, mission.params.max_speed)
        ctl = actuators.controller
        move = _Actuated(body, actuators, dt).move
    program = module.PROGRAM
    x = body.start(ctl.start_positions())
    start_cell = program.start_cells[0]
    allowed = [v for c, r, v, _ in program.initial if (c, r) == start_cell]
    # With no admissible start (the initial assumptions contradict each other) every choice
    # breaks an assumption; the controller holds and the monitor reports it.
    first = [dict(zip(program.input_names, program.valuations[v], strict=True))
             for v in (allowed or range(len(program.valuations)))]
    inputs = environment.initial(first)
    ctl.reset(x, inputs)
    steps = int(round(duration / dt))
    r = ctl.robots
    times = np.arange(steps) * dt
    positions = np.empty((steps, r, 2))
    velocities = np.empty((steps, r, 2))
    actual = np.empty((steps, r, 2))
    target_cells = np.empty((steps, 2), dtype=np.int64)
    target_formations = np.empty(steps, dtype=np.int64)
    valuation_index = np.empty(steps, dtype=np.int64)
    qp_modes = np.empty(steps, dtype=np.int8)
    formation_index = {name: k for k, name in enumerate(program.formation_names)}
    valuation_of = {v: k for k, v in enumerate(program.valuations)}
    (cell, formation) = ctl.target
    letters = _Letters(mission)
    chosen = [(dict(inputs), cell, formation, 0.0, ctl.assignment)]
    reached_at: list[float | None] = [None]
    for k in range(steps):
        t = k * dt
        if ctl.at_target(x):
            if reached_at[-1] is None:
                reached_at[-1] = t
            admissible = ctl.admissible_inputs()
            if admissible:  # none: every value breaks an assumption, keep the current ones
                inputs = environment.choose(t, inputs, admissible)
        before = ctl.stats["abstract_steps"]
        solves = ctl.stats["qp_solves"]
        u = ctl.step(x, inputs)
        if ctl.stats["abstract_steps"] != before:
            (cell, formation) = ctl.target
            chosen.append((dict(inputs), cell, formation, t, ctl.assignment))
            reached_at.append(None)
        positions[k] = x
        velocities[k] = u
        target_cells[k] = ctl.target[0]
        target_formations[k] = formation_index[ctl.target[1]]
        valuation_index[k] = valuation_of[tuple(inputs[n] for n in program.input_names)]
        # between control updates (--perturb rate) the command is held: no solve, no mode
        qp_modes[k] = HELD if ctl.stats["qp_solves"] == solves else module.qp_mode(ctl.last_qp)
        x, actual[k] = move(x, u)
        if progress is not None and k % 100 == 0:
            progress(t)
    word = tuple(letters.make(k, *step, reached)
                 for k, (step, reached) in enumerate(zip(chosen, reached_at, strict=True)))
    return Run(
        mission_file=mission.file, source_sha256=mission.source_sha256, dt=dt,
        formation_names=tuple(program.formation_names), input_names=tuple(program.input_names),
        valuations=tuple(tuple(v) for v in program.valuations), times=times,
        positions=positions, velocities=velocities, target_cells=target_cells,
        target_formations=target_formations, valuation_index=valuation_index, word=word,
        qp_solves=ctl.stats["qp_solves"], qp_failures=ctl.stats["qp_failures"],
        assumption_violations=ctl.stats["assumption_violations"], qp_modes=qp_modes,
        actual_velocities=actual, plant=body.info)


class _Letters:
    """Builds the letters of the word, computing each state's propositions once."""

    def __init__(self, mission: Mission) -> None:
        self.mission = mission
        self.props: dict[tuple[object, ...], tuple[str, ...]] = {}

    def make(self, step: int, inputs: Inputs, cell: tuple[int, int], formation: str,
             time: float, assignment: tuple[int, ...], reached: float | None) -> Letter:
        cell = (int(cell[0]), int(cell[1]))
        key = (cell, formation, *inputs.values())
        if key not in self.props:
            self.props[key] = propositions(self.mission, cell, formation, inputs)
        return Letter(step, inputs, cell, formation, time, reached, self.props[key],
                      assignment=tuple(int(i) for i in assignment))
