"""The library API: swarmspec's stages in order, on plain values. Nothing here prints.

    checked = lint_file("mission.swarm")     # front end + abstraction lint (DFTS built once)
    result = synthesize(checked)             # QP feasibility stage + GR(1) synthesis
    artifact = compile_controller(checked.mission, result.strategy, out=Path("ctl.py"))
    sim = simulate(checked.mission, result.strategy, RandomEnvironment(0), Path("runs/x"),
                   duration=60.0, dt=0.01)   # closed loop, recorded, monitored
    target = campaign_target(checked.mission, result.strategy, "mission.swarm")
                                             # for swarmspec.campaign (many runs, on Dask)

The command line (`swarmspec.cli`) calls these and owns every message and exit code.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarmspec import files, frontend, locations
from swarmspec.abstraction import dfts as dfts_mod
from swarmspec.abstraction import diagnostics as abstraction_lint
from swarmspec.abstraction.dfts import Dfts
from swarmspec.diagnostics import Diagnostic, Span, error, has_errors, sorted_unique
from swarmspec.mission import Mission
from swarmspec.source import SourceFile, read_source

if TYPE_CHECKING:  # the later stages are imported where they run: `check` needs none of them
    from swarmspec.abstraction.feasibility import Abstraction
    from swarmspec.abstraction.pruning import Cause, PrunedKind
    from swarmspec.campaign.spec import Target
    from swarmspec.codegen import emit
    from swarmspec.monitor import MonitorReport
    from swarmspec.record import Run
    from swarmspec.simulation.disturbance import Disturbance
    from swarmspec.simulation.plants import PlantSpec
    from swarmspec.simulation.simulate import Environment
    from swarmspec.synthesis import Progress, SynthesisResult
    from swarmspec.synthesis.reasons import Diagnosis
    from swarmspec.synthesis.strategy import Strategy


@dataclass(frozen=True)
class Checked:
    """A mission through the front end and the abstraction's lint checks."""

    source: SourceFile
    mission: Mission | None
    """The mission, or None when it has errors."""
    dfts: Dfts | None
    """The geometric abstraction, built once and handed on to synthesis."""
    diagnostics: tuple[Diagnostic, ...]
    timings: dict[str, float] = field(default_factory=dict)
    """Seconds spent in the front end and building the DFTS."""

    @property
    def ok(self) -> bool:
        return self.mission is not None and not has_errors(self.diagnostics)


def lint_source(source: SourceFile) -> Checked:
    """Parse, resolve and lint `source`, including the checks that need the DFTS."""
    t0 = time.perf_counter()
    front = frontend.analyse(source)
    t1 = time.perf_counter()
    if front.mission is None:
        return Checked(front.source, None, None, front.diagnostics)
    try:
        d = dfts_mod.build(front.mission)
        timings = {"front end": round(t1 - t0, 4), "dfts": round(time.perf_counter() - t1, 4)}
        found = abstraction_lint.run(front.mission, d)
    except Exception as exc:  # noqa: BLE001 (a bug must not become a traceback for the user)
        return Checked(front.source, None, None, (*front.diagnostics, error(
            "E000", f"internal error in the abstraction: {type(exc).__name__}: {exc}",
            Span.point(source.name, 1, 1),
            suggestion="this is a bug in swarmspec: please report it with the file")))
    diagnostics = tuple(sorted_unique([*front.diagnostics, *found]))
    mission = None if has_errors(diagnostics) else front.mission
    return Checked(front.source, mission, d if mission else None, diagnostics, timings)


def check_assumptions(checked: Checked) -> Checked:
    """`checked` plus the assumption checks that need the game (E610 assumptions the
    environment cannot keep, W711 not well-separated: `synthesis/separation.py`); `check`
    runs them, plain lint does not (they solve games)."""
    if not checked.ok or checked.mission is None or checked.dfts is None:
        return checked
    from swarmspec.synthesis import separation

    t0 = time.perf_counter()
    found = separation.run(checked.mission, checked.dfts)
    if not found:
        return checked
    diagnostics = tuple(sorted_unique([*checked.diagnostics, *found]))
    ok = not has_errors(diagnostics)
    return Checked(checked.source, checked.mission if ok else None,
                   checked.dfts if ok else None, diagnostics,
                   {**checked.timings, "assumptions": round(time.perf_counter() - t0, 4)})


def lint_file(path: str | Path) -> Checked:
    """`lint_source` of a file; raises `source.SourceError` when it cannot be read."""
    return lint_source(read_source(path))


def synthesize(checked: Checked, backend: str = "bdd", cross_check: bool = True,
               progress: Progress | None = None) -> SynthesisResult:
    """The QP feasibility stage on the checked mission's DFTS, then GR(1) synthesis, then the
    paper's loop: drop the moves the strategy uses that fail from their worst-case starts and
    synthesize again (`feasibility.refine`); `progress(stage, detail)` is called as the
    stages advance."""
    return synthesize_abstraction(checked, backend, cross_check, progress)[1]


def synthesize_abstraction(checked: Checked, backend: str = "bdd", cross_check: bool = True,
                           progress: Progress | None = None
                           ) -> tuple[Abstraction, SynthesisResult]:
    """`synthesize`, with the abstraction it ended on (the geometric DFTS, the pruned one and
    what was pruned, and why)."""
    from swarmspec import synthesis
    from swarmspec.abstraction import feasibility

    mission = checked.mission
    assert mission is not None, "synthesize needs a mission without errors"
    synthesis.check_backend(backend)
    if progress is not None:
        progress("qp feasibility", "")
    abstraction = feasibility.abstract(mission, checked.dfts)
    abstraction = replace(abstraction, timings={**checked.timings, **abstraction.timings})
    final, result = feasibility.refine(abstraction, lambda a: synthesis.synthesize(
        mission, backend, cross_check, a, progress))
    cause = None
    if not result.realizable and final.pruned.edges and result.explanation is not None:
        cause = _pruning_cause(mission, final, result, lambda a: synthesis.synthesize(
            mission, backend, False, a).realizable)
    return final, replace(result, timings={**final.timings, **result.timings},
                          abstraction=synthesis.AbstractionStats.of(final.pruned, cause))


@dataclass(frozen=True)
class Explained:
    """A mission's verdict and, when it is unrealizable, why (`swarmspec explain`)."""

    result: SynthesisResult
    abstraction: Abstraction
    diagnosis: Diagnosis | None
    """None when the mission is realizable (or the back end gives no explanation)."""
    pruned: tuple[PrunedKind, ...] = ()
    """For a pruned-move cause: each kind of dropped move on the way, with the QP stage's
    reason."""


def explain(checked: Checked, backend: str = "bdd", progress: Progress | None = None
            ) -> Explained:
    """Synthesize; when unrealizable, the reason class, the cores and a counter-play
    (`synthesis.reasons`)."""
    final, result = synthesize_abstraction(checked, backend, progress=progress)
    return diagnose(checked, final, result, progress)


def diagnose(checked: Checked, final: Abstraction, result: SynthesisResult,
             progress: Progress | None = None) -> Explained:
    """The diagnosis of an unrealizable `result` on the abstraction it ended on."""
    from swarmspec.abstraction import pruning
    from swarmspec.synthesis import BACKENDS, reasons

    mission = checked.mission
    assert mission is not None
    why = result.explanation
    if result.realizable or why is None or not BACKENDS[result.backend].explains:
        return Explained(result, final, None)
    if progress is not None:
        progress("explain", "counter-strategy")
    found = reasons.diagnose(mission, final.geometric, final.dfts, final.pruned.edges, why,
                             progress)
    kinds: tuple[PrunedKind, ...] = ()
    if found.unreachable is not None and found.unreachable.pruned:
        kinds = pruning.kinds(mission, final, found.unreachable.pruned)
    return Explained(result, final, found, kinds)


def _pruning_cause(mission: Mission, final: Any, result: SynthesisResult,
                   realizable: Callable[[Any], bool]) -> Cause | None:
    """When the mission is realizable on the geometric DFTS, why the dropped moves make it
    unrealizable (`abstraction.pruning`)."""
    from swarmspec import formula
    from swarmspec.abstraction import pruning

    if not realizable(replace(final, dfts=final.geometric)):
        return None
    assert result.explanation is not None
    names = {r.name for r in mission.regions}
    regions = [a.name for clause in result.explanation.core
               for a in formula.atoms(clause.body) if a.name in names]
    return pruning.explain(mission, final, regions)


def compile_controller(mission: Mission, strategy: Strategy, *, out: Path,
                       module_name: str | None = None, fmt: str = "python",
                       source_file: str | None = None) -> emit.Artifact:
    """Write the controller module (or the JSON artifact) to `out`."""
    from swarmspec.codegen import emit

    name = module_name or emit.default_module_name(mission.name)
    return emit.emit(mission, strategy, module_name=name, fmt=fmt,
                     source_file=source_file or mission.file, out=out)


@dataclass(frozen=True)
class Simulation:
    """One closed-loop run of the compiled controller, recorded and monitored."""

    mission_name: str
    duration: float
    run: Run
    report: MonitorReport
    module_path: Path
    out: Path
    wall: dict[str, float]
    """Seconds spent compiling (or loading the cached module) and simulating."""
    figures: tuple[Path, ...] = ()

    @property
    def real_time_factor(self) -> float | None:
        seconds = self.wall["simulate"]
        return self.duration / seconds if seconds > 0 else None

    def summary(self) -> dict[str, Any]:
        """What `report.json` holds."""
        from swarmspec import monitor

        factor = self.real_time_factor
        return {
            "mission": self.mission_name,
            "module": str(self.module_path),
            "duration_s": self.duration,
            "dt_s": self.run.dt,
            "wall_s": {k: round(v, 3) for k, v in self.wall.items()},
            "real_time_factor": round(factor, 1) if factor is not None else None,
            "monitor": monitor.report_json(self.report),
        }


def simulate(mission: Mission, strategy: Strategy, environment: Environment, out: Path, *,
             duration: float, dt: float, progress: Callable[[float], None] | None = None,
             plot: bool = False, gif: bool = False,
             disturbance: Disturbance | None = None,
             plant: PlantSpec | None = None) -> Simulation:
    """Compile (cached by source and toolchain hash), run (on `plant`, default the ideal one;
    under `disturbance`, if given), save the record under `out`, monitor it, write
    `report.json` and, if asked, the figures."""
    from swarmspec import monitor, record
    from swarmspec.codegen import emit
    from swarmspec.simulation.plants import IDEAL
    from swarmspec.simulation.simulate import load_module
    from swarmspec.simulation.simulate import simulate as run_closed_loop

    t0 = time.perf_counter()
    module_path = emit.cached_module(mission, strategy, locations.cache_dir())
    module = load_module(module_path)
    t1 = time.perf_counter()
    run = run_closed_loop(module, mission, environment, duration=duration, dt=dt,
                          progress=progress, disturbance=disturbance,
                          plant=plant or IDEAL)
    t2 = time.perf_counter()
    record.save(run, out)
    report = monitor.check(mission, run)
    sim = Simulation(mission.name, duration, run, report, module_path, out,
                     {"compile": t1 - t0, "simulate": t2 - t1})
    files.write_text(out / "report.json",
                     json.dumps(sim.summary(), indent=1, sort_keys=True) + "\n")
    if not (plot or gif):
        return sim
    from swarmspec.viz.animation import animate
    from swarmspec.viz.figures import figures

    paths = figures(mission, run, out, gif=gif) if plot else [animate(mission, run,
                                                                       out / "run.gif")]
    return replace(sim, figures=tuple(paths))


def campaign_target(mission: Mission, strategy: Strategy, file: str) -> Target:
    """A mission ready for `swarmspec.campaign`: its module compiled (cached, as for
    `simulate`) and read, so the campaign can ship the text to its workers."""
    from swarmspec.campaign.spec import Target
    from swarmspec.codegen import emit

    path = emit.cached_module(mission, strategy, locations.cache_dir())
    return Target(mission, file, path.stem, path.read_text(encoding="utf-8"))

