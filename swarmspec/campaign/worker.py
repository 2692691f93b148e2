"""One campaign run, where it executes (a Dask worker, or this process): simulate, monitor,
reduce to one JSON line.

The compiled controller arrives as its text (workers share no file system with the
client): it is written to a temporary file of this process and imported from there,
once per module.
"""

from __future__ import annotations

import atexit
import math
import os
import shutil
import socket
import tempfile
import time
from pathlib import Path
from typing import Any

from swarmspec import files, monitor
from swarmspec.campaign.perturb import disturbance, label
from swarmspec.campaign.spec import RunSpec, Target
from swarmspec.mission import Mission
from swarmspec.record import Run
from swarmspec.simulation.contract import ControllerModule
from swarmspec.simulation.simulate import RandomEnvironment, load_module, simulate

RESULT_VERSION = 1

UNREPEATABLE = ("wall_s", "cpu_s", "worker")
"""The fields of a line that depend on where and when the run executed, not on its seed."""


_modules: dict[str, ControllerModule] = {}
_folder: list[Path] = []


def _module(target: Target) -> ControllerModule:
    """The target's controller module, imported from a temporary file of this process."""
    if target.module_sha256 not in _modules:
        if not _folder:
            folder = Path(tempfile.mkdtemp(prefix="swarmspec-campaign-"))
            atexit.register(shutil.rmtree, folder, ignore_errors=True)
            _folder.append(folder)
        path = _folder[0] / f"{target.module_name}_{target.module_sha256[:12]}.py"
        files.write_text(path, target.module_text)
        _modules[target.module_sha256] = load_module(path)
    return _modules[target.module_sha256]


def run_one(target: Target, spec: RunSpec) -> dict[str, Any]:
    """Simulate and monitor one run; its JSON line (an error is a result too, not a crash)."""
    start, cpu = time.perf_counter(), time.thread_time()
    line: dict[str, Any] = {
        "v": RESULT_VERSION, "mission": target.mission.name, "file": target.file,
        "point": label(spec.levels), "perturbation": dict(spec.levels), "run": spec.index,
        "seed": spec.seed, "duration_s": spec.duration, "dt_s": spec.dt,
    }
    plant = spec.plant.to_json()
    if plant is not None:  # the ideal plant's lines read as those written before plants
        line["plant"] = plant
    try:
        run = simulate(_module(target), target.mission, RandomEnvironment(seed=spec.seed),
                       duration=spec.duration, dt=spec.dt,
                       disturbance=disturbance(spec.levels, spec.seed), plant=spec.plant)
        line.update(measure(target.mission, run))
    except Exception as exc:  # noqa: BLE001 (one broken run must not end the campaign)
        line.update(verdict="error", error=f"{type(exc).__name__}: {exc}")
    line["wall_s"] = round(time.perf_counter() - start, 4)
    line["cpu_s"] = round(time.thread_time() - cpu, 4)  # this run's own CPU, load or not
    line["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return line


def _finite(value: float | None, digits: int = 6) -> float | None:
    if value is None or not math.isfinite(value):
        return None  # JSON has no infinity: no robot was ever near an obstacle
    return round(value, digits)


def _move_times(run: Run) -> list[float]:
    """How long each abstract move (a change of cell or formation) took to reach."""
    return [round(b.time_reached - b.time_chosen, 6)
            for a, b in zip(run.word, run.word[1:], strict=False)
            if (a.cell, a.formation) != (b.cell, b.formation) and b.time_reached is not None]


def _certified(run: Run) -> int | None:
    """Control steps solved under the fixed-time certificate (None: the record has no modes)."""
    counts = run.qp_mode_counts()
    return None if counts is None else counts["certified"]


def measure(mission: Mission, run: Run) -> dict[str, Any]:
    """The monitor's verdict and margins of one run, as JSON values."""
    report = monitor.check(mission, run)
    stats = report.stats
    params = mission.params
    failures: dict[str, int] = {}
    for f in report.failures():
        failures[f.kind] = failures.get(f.kind, 0) + 1
    warnings = sorted({f.kind for f in report.findings if f.severity == monitor.WARNING})
    longest = stats.get("longest_step", 0.0)
    certified = _certified(run)
    return {
        "verdict": "pass" if report.ok else "fail",
        "failures": failures,
        "warnings": warnings,
        "min_separation": _finite(stats.get("min_separation")),
        "separation": params.separation,
        "min_clearance": _finite(stats.get("min_obstacle_clearance")),
        "min_boundary_clearance": _finite(stats.get("min_boundary_clearance")),
        "longest_move_s": _finite(longest),
        "settle_time_s": params.settle_time,
        "settle_margin_s": _finite(params.settle_time - longest),
        "move_times_s": _move_times(run),
        "abstract_steps": len(run.word) - 1,
        "qp_solves": run.qp_solves,
        "qp_failures": run.qp_failures,
        "certified_solves": certified,
        "certified_share": None if certified is None or not run.qp_solves
        else round(certified / run.qp_solves, 6),
        "assumption_violations": run.assumption_violations,
    }
