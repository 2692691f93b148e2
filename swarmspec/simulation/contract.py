"""What simulation and campaigns call on a generated controller module, and on a plant, as
protocols.

The module's contract is the design document controller-api.md (docs/controller.md, "The
API"); the module imports nothing of swarmspec (it pastes `swarmspec.controller` verbatim),
so its values are typed by these protocols, which `simulate.load_module` applies where it
imports one. Only what the simulator and the campaign workers read is declared; the module
has more (MISSION, SOURCE_SHA256, AssumptionViolation, ...), which the tests of the
generated code check.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Protocol

import numpy as np

from swarmspec.controller.program import Cell, State
from swarmspec.formula import Value
from swarmspec.record import PlantInfo

Inputs = dict[str, Value]
"""Input name -> value."""


class ControllerProgram(Protocol):
    """The module's `PROGRAM` (a `controller.program.Program`): the strategy's tables."""

    @property
    def input_names(self) -> tuple[str, ...]: ...

    @property
    def formation_names(self) -> tuple[str, ...]: ...

    @property
    def start_cells(self) -> tuple[Cell, ...]: ...

    @property
    def valuations(self) -> tuple[tuple[Value, ...], ...]:
        """Every combination of input values, in the order of the domains' product."""

    @property
    def initial(self) -> tuple[tuple[int, int, int, int], ...]:
        """(column, row, index into `valuations`, node) for every admissible start."""


class SwarmController(Protocol):
    """A `Controller()` of the module (a `controller.runtime.SwarmController`)."""

    @property
    def robots(self) -> int: ...

    @property
    def target(self) -> State:
        """The ((c, r), formation) now steered to (set by `reset`)."""

    @property
    def assignment(self) -> tuple[int, ...]:
        """Robot i -> the slot of the target formation it is steered to."""

    @property
    def stats(self) -> Mapping[str, int]:
        """Counters, among them "qp_solves", "qp_failures", "abstract_steps" and
        "assumption_violations"."""

    @property
    def last_qp(self) -> object:
        """The last QP result, in the module's own type: read by the module's `qp_mode`."""

    def start_positions(self) -> np.ndarray: ...

    def reset(self, positions: np.ndarray, inputs: Mapping[str, Value]) -> None: ...

    def step(self, positions: np.ndarray, inputs: Mapping[str, Value]) -> np.ndarray:
        """Velocities (robots, 2) for the positions (robots, 2)."""

    def at_target(self, positions: np.ndarray) -> bool: ...

    def admissible_inputs(self) -> list[Inputs]:
        """The inputs the strategy has a move for, once the target is reached."""


class ControllerModule(Protocol):
    """A generated controller module, as the simulator and the campaign workers use it."""

    @property
    def PROGRAM(self) -> ControllerProgram: ...

    def Controller(self, *, on_assumption_violation: str = "raise",
                   **overrides: object) -> SwarmController: ...

    def qp_mode(self, result: object) -> int:
        """The code of the step that gave `result` (a `QpMode`, an int)."""


class PlantError(Exception):
    """A plant that cannot fly a run (the message says what is wrong and how to fix it)."""


class Plant(Protocol):
    """The robots of one run (`plants.py`): built by `plants.PlantSpec.build`, closed after it."""

    @property
    def info(self) -> PlantInfo:
        """Name, parameters and speed envelope, as the run record keeps them."""

    def start(self, positions: np.ndarray) -> np.ndarray:
        """Put the robots at rest at `positions` (robots, 2); where they are."""

    def move(self, positions: np.ndarray, command: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Fly `command` (robots, 2), held for one step, from `positions` (where the plant
        last said the robots are): the positions a step on, and the robots' velocity as the
        step began (its right limit: for a plant that takes a command at once, the command)."""

    def close(self) -> None: ...
