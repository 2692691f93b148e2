"""A recorded closed-loop run: what `simulate` writes and `monitor` reads.

Files in a run directory:
  trajectory.npz  arrays `times` (T,), `positions` (T, r, 2), `velocities` (T, r, 2) (the
                  commanded ones), `actual_velocities` (T, r, 2) (the robots' own, as the
                  plant reports them), `target_cells` (T, 2), `target_formations` (T,),
                  `valuations` (T,), `qp_modes` (T,): what each control step was, a code of
                  `controller.program.QpMode`
  trajectory.csv  the same, one row per sample, inputs by name
  word.jsonl      one letter of the abstract word per line (see `Letter`)
  run.json        metadata: mission, dt, formation and input names, valuations, counters,
                  the plant (`PlantInfo`)
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarmspec import files
from swarmspec.controller.program import QP_MODES as QP_MODES
from swarmspec.formula import Value
from swarmspec.mission import Cell

HELD = len(QP_MODES)
"""The `qp_modes` code of a sample at which the controller did not solve (its command held
between two control updates): not a solve, so no mode counts it."""
SAMPLE_MODES = (*QP_MODES, "held")
"""Names of the `qp_modes` codes: the QP's modes, then `HELD`."""

TRAJECTORY, TRAJECTORY_CSV = "trajectory.npz", "trajectory.csv"
WORD, META = "word.jsonl", "run.json"
FILES = (TRAJECTORY, TRAJECTORY_CSV, WORD, META)
"""The files `save` writes in a run directory."""


@dataclass(frozen=True)
class Letter:
    """Letter k of the abstract word: inputs e_k and abstract state s_k.

    `inputs` are the values the controller read when it chose s_k (for k = 0,
    the inputs given to `reset`); `time_chosen` is when s_k became the
    target, `time_reached` when the swarm reached it (None if it never did).
    `props` are the atomic propositions holding at s_k (regions, formation,
    true bool inputs, `name==value` for enum inputs). `assignment` is the
    controller's robot-to-slot assignment for s_k: robot i is steered to slot
    `assignment[i]` of s_k's formation (None in records written before it existed).
    """

    step: int
    inputs: dict[str, Value]
    cell: Cell
    formation: str
    time_chosen: float
    time_reached: float | None
    props: tuple[str, ...]
    assumption_ok: bool = True
    assignment: tuple[int, ...] | None = None

    def to_json(self) -> dict[str, object]:
        d = asdict(self)
        d["cell"] = list(self.cell)
        d["props"] = list(self.props)
        d["assignment"] = None if self.assignment is None else list(self.assignment)
        return d

    @staticmethod
    def from_json(d: dict[str, Any]) -> Letter:
        """The letter of one line of word.jsonl (the values JSON gives)."""
        cell = d["cell"]
        assert isinstance(cell, list)
        return Letter(
            step=int(d["step"]),
            inputs=dict(d["inputs"]),
            cell=(int(cell[0]), int(cell[1])),
            formation=str(d["formation"]),
            time_chosen=float(d["time_chosen"]),
            time_reached=None if d["time_reached"] is None else float(d["time_reached"]),
            props=tuple(d["props"]),
            assumption_ok=bool(d.get("assumption_ok", True)),
            assignment=None if d.get("assignment") is None else tuple(
                int(v) for v in d["assignment"]),
        )


@dataclass(frozen=True)
class PlantInfo:
    """What a run flew on (`simulation.plants`): the plant, its parameters, its speed envelope."""

    name: str = "ideal"
    speed_overshoot: float = 0.0
    """The plant's declared envelope: its robots' actual speed stays within
    (1 + speed_overshoot) max_speed while every command is within max_speed."""
    parameters: tuple[tuple[str, float | str], ...] = ()

    def to_json(self) -> dict[str, object]:
        return {"name": self.name, "speed_overshoot": self.speed_overshoot,
                "parameters": dict(self.parameters)}

    @staticmethod
    def from_json(d: object) -> PlantInfo:
        """The plant of run.json's "plant" (a ValueError naming what is malformed)."""
        if not isinstance(d, dict) or not isinstance(d.get("parameters", {}), dict):
            raise ValueError('"plant" must be an object with "name", "speed_overshoot" and '
                             '"parameters" (an object)')
        overshoot = d.get("speed_overshoot")
        if isinstance(overshoot, bool) or not isinstance(overshoot, (int, float)) \
                or not math.isfinite(overshoot) or overshoot < 0:
            raise ValueError(f'"plant": "speed_overshoot" must be a number >= 0, not '
                             f'{json.dumps(overshoot)[:40]}')
        return PlantInfo(str(d.get("name")), float(overshoot),
                         tuple(sorted(d.get("parameters", {}).items())))


@dataclass(frozen=True)
class Run:
    mission_file: str
    source_sha256: str
    dt: float
    formation_names: tuple[str, ...]
    input_names: tuple[str, ...]
    valuations: tuple[tuple[Value, ...], ...]
    times: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    target_cells: np.ndarray
    target_formations: np.ndarray
    valuation_index: np.ndarray
    word: tuple[Letter, ...]
    qp_solves: int
    qp_failures: int
    assumption_violations: int
    qp_modes: np.ndarray | None = None
    """(T,) per sample, an index into SAMPLE_MODES: the mode of the solve at that sample, or
    HELD (None in records written before it existed)."""
    actual_velocities: np.ndarray | None = None
    """(T, r, 2) the robots' velocity at each sample as the plant reports it, where
    `velocities` are the commands (None in records written before it existed)."""
    plant: PlantInfo = PlantInfo()

    def qp_mode_counts(self) -> dict[str, int] | None:
        """Solves per QP mode (samples where the command was held are no solve), or None
        when the record has no modes."""
        if self.qp_modes is None:
            return None
        counts = np.bincount(np.asarray(self.qp_modes, dtype=np.int64),
                             minlength=len(SAMPLE_MODES))
        return {name: int(n) for name, n in zip(QP_MODES, counts, strict=False)}

    @property
    def robots(self) -> int:
        return int(self.positions.shape[1])

    @property
    def duration(self) -> float:
        return float(self.times[-1]) if len(self.times) else 0.0


def save(run: Run, directory: Path) -> None:
    """Write the run's files into `directory` (created), each atomically (`swarmspec.files`):
    a failed save leaves each file as it was, or new, never half written."""
    directory.mkdir(parents=True, exist_ok=True)
    arrays = {"times": run.times, "positions": run.positions, "velocities": run.velocities,
              "target_cells": run.target_cells, "target_formations": run.target_formations,
              "valuations": run.valuation_index}
    if run.qp_modes is not None:
        arrays["qp_modes"] = run.qp_modes
    if run.actual_velocities is not None:
        arrays["actual_velocities"] = run.actual_velocities
    with files.replacing(directory / TRAJECTORY) as npz:
        np.savez_compressed(npz, allow_pickle=False, **arrays)
    _write_csv(run, directory / TRAJECTORY_CSV)
    with files.replacing_text(directory / WORD) as out:
        for letter in run.word:
            out.write(json.dumps(letter.to_json(), sort_keys=True) + "\n")
    meta = {
        "mission_file": run.mission_file,
        "source_sha256": run.source_sha256,
        "dt": run.dt,
        "formation_names": list(run.formation_names),
        "input_names": list(run.input_names),
        "valuations": [list(v) for v in run.valuations],
        "qp_solves": run.qp_solves,
        "qp_failures": run.qp_failures,
        "assumption_violations": run.assumption_violations,
        "qp_modes": run.qp_mode_counts(),
        "plant": run.plant.to_json(),
    }
    files.write_text(directory / META, json.dumps(meta, indent=1, sort_keys=True) + "\n")


def _write_csv(run: Run, path: Path) -> None:
    header = ["time"]
    for i in range(run.robots):
        header += [f"x{i}", f"y{i}"]
    header += ["target_column", "target_row", "target_formation", *run.input_names]
    if run.qp_modes is not None:
        header.append("qp_mode")
    with files.replacing_text(path, newline="") as out:
        writer = csv.writer(out)
        writer.writerow(header)
        for k, t in enumerate(run.times):
            values = run.valuations[int(run.valuation_index[k])]
            row: list[object] = [f"{t:.4f}"]
            row += [f"{v:.5f}" for v in run.positions[k].reshape(-1)]
            row += [int(run.target_cells[k][0]), int(run.target_cells[k][1]),
                    run.formation_names[int(run.target_formations[k])], *values]
            if run.qp_modes is not None:
                row.append(SAMPLE_MODES[int(run.qp_modes[k])])
            writer.writerow(row)


def load(directory: Path) -> Run:
    meta = json.loads((directory / META).read_text(encoding="utf-8"))
    arrays = np.load(directory / TRAJECTORY)
    word = tuple(Letter.from_json(json.loads(line)) for line in
                 (directory / WORD).read_text(encoding="utf-8").splitlines() if line)
    return Run(
        mission_file=meta["mission_file"], source_sha256=meta["source_sha256"], dt=meta["dt"],
        formation_names=tuple(meta["formation_names"]), input_names=tuple(meta["input_names"]),
        valuations=tuple(tuple(v) for v in meta["valuations"]),
        times=arrays["times"], positions=arrays["positions"], velocities=arrays["velocities"],
        target_cells=arrays["target_cells"], target_formations=arrays["target_formations"],
        valuation_index=arrays["valuations"], word=word, qp_solves=meta["qp_solves"],
        qp_failures=meta["qp_failures"], assumption_violations=meta["assumption_violations"],
        qp_modes=arrays["qp_modes"] if "qp_modes" in arrays.files else None,
        actual_velocities=(arrays["actual_velocities"] if "actual_velocities" in arrays.files
                           else None),
        plant=PlantInfo.from_json(meta["plant"]) if "plant" in meta else PlantInfo())
