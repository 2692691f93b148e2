"""`swarmspec simulate MISSION`: the compiled controller in closed loop, monitored."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from contextlib import AbstractContextManager, nullcontext
from pathlib import Path

from swarmspec import files, locations, pipeline, record
from swarmspec.cli.campaign import (
    add_perturb_option,
    add_plant_options,
    disturbance,
    plant_spec,
)
from swarmspec.cli.common import (
    EXIT_CANNOT_RUN,
    SEED,
    add_command,
    add_dt,
    add_duration,
    add_format,
    error,
    in_range,
    load,
    simulation_problem,
    synthesized,
    unwritable,
)
from swarmspec.cli.output import Output, envelope
from swarmspec.mission import Mission
from swarmspec.monitor import exit_code, render_table
from swarmspec.simulation.disturbance import Disturbance
from swarmspec.simulation.plants import PlantError, PlantSpec
from swarmspec.simulation.scenario import ScenarioEnvironment
from swarmspec.simulation.simulate import (
    Environment,
    RandomEnvironment,
    ScenarioError,
    load_scenario,
)
from swarmspec.synthesis.strategy import Strategy

EXAMPLES = """\
examples:
  swarmspec simulate specs/paper_case.swarm --plot
  swarmspec simulate specs/paper_case.swarm --inputs scenario.json --gif
  swarmspec simulate specs/warehouse.swarm --random --seed 3 --duration 120
  swarmspec simulate specs/paper_case.swarm --seed 7 --perturb noise=0.01 --perturb rate=50
  swarmspec simulate specs/paper_case.swarm --plant lag --lag 0.2
  swarmspec simulate specs/paper_case.swarm --plant crazyflie --duration 20
exit status: 0 the run satisfies the mission, 1 it does not (or errors), 2 cannot run,
3 inconclusive: the run ended waiting for a liveness guarantee (docs/simulation.md)
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "simulate", "simulate the compiled controller in closed loop and check "
                    "the run with the monitor", run, EXAMPLES)
    p.add_argument("file", metavar="MISSION")
    source = p.add_mutually_exclusive_group()
    source.add_argument("--inputs", metavar="SCENARIO",
                        help="scenario JSON: initial values and timed events")
    source.add_argument("--random", action="store_true",
                        help="a random environment that respects the assumptions (default)")
    add_duration(p)
    add_dt(p)
    p.add_argument("--seed", type=in_range(SEED), default=0, metavar="N",
                   help="seed of the random environment and of the --perturb noise "
                        f"({SEED.range_text()})")
    add_perturb_option(p, grid=False)
    add_plant_options(p)
    p.add_argument("--out", metavar="DIR",
                   help="run directory (default: runs/<mission> in the user's swarmspec "
                        "folder, ~/.cache/swarmspec)")
    p.add_argument("--plot", action="store_true", help="write the PNG figures")
    p.add_argument("--gif", action="store_true", help="write an animation (run.gif)")
    add_format(p)


class _Progress(AbstractContextManager["_Progress"]):
    """A tqdm bar over simulated seconds; it appears only once the run has taken 1 s."""

    def __init__(self, duration: float) -> None:
        from tqdm import tqdm

        self._bar = tqdm(total=round(duration), unit="sim s", leave=False, delay=1.0,
                         bar_format="{l_bar}{bar}| {n:.0f}/{total:.0f} s [{elapsed}]")
        self._shown = 0

    def __call__(self, t: float) -> None:
        if int(t) > self._shown:
            self._bar.update(int(t) - self._shown)
            self._shown = int(t)

    def __exit__(self, *exc: object) -> None:
        self._bar.close()


def progress(duration: float) -> AbstractContextManager[Callable[[float], None] | None]:
    """A progress bar when the user watches a terminal; nothing when output is redirected."""
    if sys.stdout.isatty() and sys.stderr.isatty():
        return _Progress(duration)
    return nullcontext(None)


def environment(scenario: str | Path | None, seed: int, mission: Mission,
                output: Output) -> Environment | int:
    """The scenario file's environment, or a seeded random one (an exit code on a bad file)."""
    if scenario is None:
        return RandomEnvironment(seed=seed)
    try:
        return load_scenario(Path(scenario), mission)
    except ScenarioError as exc:
        return output.cannot_run(str(exc))


REPORT = "report.json"
"""The monitor's report `pipeline.simulate` writes beside the run's files."""


def late_events(env: Environment, duration: float) -> None:
    """Warn of each scenario event after the run's end, naming its line: it never applies."""
    if isinstance(env, ScenarioEnvironment):
        for warning in env.late(duration):
            print(warning, file=sys.stderr)


def default_out(mission: Mission) -> Path:
    return locations.runs_dir() / mission.name


def simulate_and_report(mission: Mission, strategy: Strategy, env: Environment, out: Path, *,
                        duration: float, dt: float, plot: bool, gif: bool,
                        output: Output | None = None,
                        perturbation: Disturbance | None = None,
                        plant: PlantSpec | None = None) -> int:
    """Simulate, print the monitor's table (or, as JSON, the run's summary); the monitor's
    exit code."""
    try:
        with progress(duration) as bar:
            sim = pipeline.simulate(mission, strategy, env, out, duration=duration, dt=dt,
                                    progress=bar, plot=plot, gif=gif, disturbance=perturbation,
                                    plant=plant)
        # the folder holds this run alone: figures an earlier run drew, and this one did
        # not, would sit beside the new data as if they showed it
        files.keep_only(out, [*(out / name for name in record.FILES), out / REPORT,
                              *sim.figures])
    except (PlantError, OSError) as exc:
        # a plant that failed to start or stopped mid-run (the Crazyflie model), or a full
        # disk: each file is whole, old or new (swarmspec.files)
        message = str(exc) if isinstance(exc, PlantError) else (
            f"cannot write {exc.filename or out}: {exc.strerror or exc}; the run is "
            f"not complete in {out} (each file in it is whole: the new one or the one "
            "that was there); free some space or choose another --out")
        if output is None:
            error(message)
            return EXIT_CANNOT_RUN
        return output.cannot_run(message)
    if output is not None and output.json:
        output.result = {**sim.summary(), "out": str(out),
                         "figures": [str(p) for p in sim.figures]}
        return exit_code(sim.report)
    seconds = sim.wall["simulate"]
    print(f"simulated {duration:g} s in {seconds:.2f} s ({sim.real_time_factor or 0:.0f}x real "
          f"time), {len(sim.run.word) - 1} abstract steps; run written to {out}/")
    print(render_table(sim.report))
    if sim.figures:
        print("figures: " + ", ".join(str(p) for p in sim.figures))
    return exit_code(sim.report)


def output_folders_problem(out: Path, explicit: bool) -> str | None:
    """Why the run (in `out`, given with --out if `explicit`) or the module cache cannot be
    written; asked before any work."""
    return unwritable(out, "--out" if explicit else None, "--out DIR") \
        or unwritable(locations.cache_dir(), None)


@envelope("simulate")
def run(args: argparse.Namespace, output: Output) -> int:
    if args.out:
        problem = output_folders_problem(Path(args.out), True)
        if problem is not None:
            return output.cannot_run(problem)
    checked = load(args.file, output)
    if isinstance(checked, int):
        return checked
    assert checked.mission is not None
    if not args.out:
        problem = output_folders_problem(default_out(checked.mission), False)
        if problem is not None:
            return output.cannot_run(problem)
    env = environment(args.inputs, args.seed, checked.mission, output)
    if isinstance(env, int):
        return env
    problem = simulation_problem(args.duration, args.dt, checked.mission) \
        or plant_spec(args).problem(args.dt, checked.mission)
    if problem is not None:
        return output.cannot_run(problem)
    perturbation = disturbance(args.perturb, args.seed, args.dt)
    if isinstance(perturbation, int):
        return perturbation
    late_events(env, args.duration)
    result = synthesized(checked, args.file, "nothing was simulated")
    if isinstance(result, int):
        return result
    assert result.strategy is not None
    out = Path(args.out) if args.out else default_out(checked.mission)
    return simulate_and_report(checked.mission, result.strategy, env, out,
                               duration=args.duration, dt=args.dt, plot=args.plot, gif=args.gif,
                               output=output, perturbation=perturbation,
                               plant=plant_spec(args))
