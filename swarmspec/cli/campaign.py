"""`swarmspec campaign MISSION...`: many seeded, perturbed closed-loop runs on Dask, monitored,
recorded as they finish, summarised."""

from __future__ import annotations

import argparse
import os
import signal
import sys
from pathlib import Path
from typing import Any

from swarmspec import locations, pipeline
from swarmspec.campaign import perturb
from swarmspec.campaign.execute import ExecuteError, OnDask, Serial, probe_scheduler
from swarmspec.campaign.run import SUMMARY_JSON, SUMMARY_TEXT, Campaign, Outcome
from swarmspec.campaign.run import run as run_campaign
from swarmspec.campaign.spec import PlanError, Target, planned_runs
from swarmspec.campaign.store import FILE, StoreError
from swarmspec.campaign.summary import render
from swarmspec.cli.common import (
    EXIT_CANNOT_RUN,
    EXIT_ERRORS,
    SEED,
    add_command,
    add_dt,
    add_duration,
    error,
    in_range,
    realizable,
    simulation_problem,
    unwritable,
    warn_if_vacuous,
)
from swarmspec.cli.output import Output
from swarmspec.controller.params import Param
from swarmspec.simulation.disturbance import Disturbance
from swarmspec.simulation.plants import PLANTS, PlantSpec

EXAMPLES = """\
examples:
  swarmspec campaign specs/paper_case.swarm --runs 1000
  swarmspec campaign specs/paper_case.swarm --runs 50 --perturb noise=0:0.01:0.002
  swarmspec campaign specs/*.swarm --perturb rate=50,20 --perturb lag=0.05
  swarmspec campaign specs/paper_case.swarm --runs 20 --plant lag --lag 0.2
  swarmspec campaign specs/paper_case.swarm --scheduler tcp://head-node:8786 --runs 5000
  swarmspec campaign specs/paper_case.swarm --runs 1000 --out study --resume
exit status: 0 every run satisfies its mission, 1 some run does not (or errors),
             2 cannot run
"""

PERTURB_HELP = "; ".join(f"{p.key} [{p.unit}]" for p in perturb.PERTURBATIONS)


RUNS = Param(None, "runs per point", kind="integer", minimum=1, maximum=1_000_000)
WORKERS = Param(None, "worker processes", kind="integer", minimum=0, maximum=1024)


def add_perturb_option(p: argparse.ArgumentParser, *, grid: bool) -> None:
    """`--perturb KEY=VALUE`, shared with `simulate` so a campaign's run repeats alone."""
    values = "VALUE[,VALUE...] or START:STOP:STEP" if grid else "VALUE"
    p.add_argument("--perturb", action="append", default=[], metavar="KEY=VALUE",
                   help=f"a disturbance, KEY={values} (repeatable): {PERTURB_HELP}; "
                        "see docs/campaign.md")


LAG = Param(None, "time constant of --plant lag", unit="s", minimum=0.0, exclusive=True,
            maximum=10.0)


def add_plant_options(p: argparse.ArgumentParser) -> None:
    """`--plant NAME` and `--lag SECONDS`, shared with `simulate` so a campaign's run repeats
    alone."""
    p.add_argument("--plant", choices=PLANTS, default="ideal",
                   help="what flies the commands: ideal (x += dt u, default), lag (a "
                        "first-order velocity lag) or crazyflie (crazyflow's Crazyflie model, "
                        "the extra swarmspec[crazyflie]); see docs/flying.md")
    p.add_argument("--lag", type=in_range(LAG), metavar="SECONDS",
                   help=f"time constant of --plant lag ({LAG.range_text()}; default: the "
                        "mission's velocity_lag)")


def plant_spec(args: argparse.Namespace) -> PlantSpec:
    """The plant of --plant and --lag (`PlantSpec.problem` says whether it can fly)."""
    return PlantSpec(args.plant, args.lag)


def disturbance(options: list[str], seed: int, dt: float) -> Disturbance | None | int:
    """`simulate --perturb`'s disturbance (None without one; an exit code on bad options)."""
    try:
        grid = perturb.parse(options)
        if any(len(levels) > 1 for levels in grid.values()):
            raise perturb.PerturbError("simulate takes one level per --perturb key; a grid "
                                       "of levels is for 'swarmspec campaign'")
        (levels,) = perturb.points(grid)
        perturb.check(levels, dt)
    except perturb.PerturbError as exc:
        error(str(exc))
        return EXIT_CANNOT_RUN
    return perturb.disturbance(levels, seed) if levels else None


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "campaign", "many seeded, perturbed closed-loop runs on Dask, each "
                    "checked by the monitor, with a summary", run, EXAMPLES,
                    description="Run N closed-loop simulations per mission and per point of "
                    "the --perturb grid, on a Dask LocalCluster (default) or an existing "
                    "cluster, and summarise the monitor's verdicts.")
    p.add_argument("files", nargs="+", metavar="MISSION")
    p.add_argument("--runs", type=in_range(RUNS), default=100, metavar="N",
                   help=f"runs per mission and perturbation point ({RUNS.range_text()}; "
                        "default 100)")
    p.add_argument("--seed", type=in_range(SEED), default=0, metavar="S",
                   help=f"campaign seed; run i is seeded from (S, i) ({SEED.range_text()}; "
                        "default 0)")
    add_duration(p, "simulated seconds per run")
    add_dt(p, "simulation time step")
    add_perturb_option(p, grid=True)
    add_plant_options(p)
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=in_range(WORKERS), metavar="N",
                       help="worker processes of the local cluster (default: one per "
                            f"core, {os.cpu_count()} here); 0 runs in this process")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="submit to the Dask scheduler at ADDRESS (tcp://host:8786)")
    p.add_argument("--out", metavar="DIR",
                   help="campaign directory (default: runs/campaign/<missions> in the "
                        "user's swarmspec folder)")
    p.add_argument("--resume", action="store_true",
                   help="finish the campaign recorded in --out, without rerunning its runs")
    p.add_argument("--no-figures", action="store_true", help="skip the PNG figures")


class _Bar:
    """A tqdm bar over runs, on standard error, when the user watches a terminal."""

    def __init__(self) -> None:
        self._bar: Any = None

    def __call__(self, done: int, total: int) -> None:
        if self._bar is None:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=done, unit="run", leave=False,
                             disable=not (sys.stdout.isatty() and sys.stderr.isatty()))
        else:
            self._bar.update(done - self._bar.n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def _options(args: argparse.Namespace) -> dict[str, tuple[float, ...]] | int:
    """The perturbation grid (an exit code if it, or the campaign's size, is bad), before
    any mission is compiled. The other numbers were checked by argparse (`in_range`),
    --duration against --dt by `simulation_problem`."""
    try:
        grid = perturb.parse(args.perturb)
        points = perturb.points(grid)
        planned_runs(len(args.files), len(points), args.runs)
        for levels in points:
            perturb.check(levels, args.dt)
    except (perturb.PerturbError, PlanError) as exc:
        error(str(exc))
        return EXIT_CANNOT_RUN
    return grid


def _targets(files: list[str]) -> list[Target] | int:
    twice = sorted({f for f in files if files.count(f) > 1})
    if twice:
        error(f"{twice[0]} is given twice; a campaign runs each mission once per point")
        return EXIT_CANNOT_RUN
    targets = []
    for path in files:
        got = realizable(path, Output("campaign"))
        if isinstance(got, int):
            return got
        checked, result = got
        warn_if_vacuous(path, result)
        assert checked.mission is not None and result.strategy is not None
        targets.append(pipeline.campaign_target(checked.mission, result.strategy, path))
    return targets


def default_out(targets: list[Target]) -> Path:
    return locations.runs_dir() / "campaign" / "+".join(t.mission.name for t in targets)


def _report(outcome: Outcome) -> None:
    rate = outcome.ran / outcome.wall_s if outcome.wall_s > 0 else 0.0
    if outcome.ran:
        print(f"{outcome.ran} run(s) on {outcome.where} in {outcome.wall_s:.1f} s "
              f"({rate:.2f} runs/s)" + (f"; {outcome.resumed} already recorded"
                                        if outcome.resumed else ""))
    else:
        print(f"nothing left to run: all {outcome.total} run(s) were already recorded "
              "(a larger --runs, or more --perturb levels, adds runs)")
    print(render(outcome.groups))
    print(f"\nrecord: {outcome.out / FILE}; summary: {outcome.out / SUMMARY_TEXT}, "
          f"{outcome.out / SUMMARY_JSON}")
    if outcome.figures:
        print("figures: " + ", ".join(str(p) for p in outcome.figures))


def _tell(message: str) -> None:
    print(message)
    sys.stdout.flush()  # before the progress bar and the runs' own output


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM (a batch system's stop) shuts the cluster down too


def run(args: argparse.Namespace) -> int:
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        return _campaign(args)
    finally:
        signal.signal(signal.SIGTERM, previous)


def _folders_problem(out: Path | None) -> str | None:
    """Why the campaign (in `out`, given with --out; None: the default folder under the
    runs folder) or the module cache cannot be written; asked before any run."""
    return (unwritable(out, "--out") if out is not None
            else unwritable(locations.runs_dir() / "campaign", None, "--out DIR")) \
        or unwritable(locations.cache_dir(), None)


def _campaign(args: argparse.Namespace) -> int:
    grid = _options(args)
    if isinstance(grid, int):
        return grid
    problem = plant_spec(args).problem(args.dt) \
        or _folders_problem(Path(args.out) if args.out else None)
    if problem is not None:
        error(problem)
        return EXIT_CANNOT_RUN
    if args.scheduler:
        try:  # before the missions are compiled: a wrong address costs seconds, not minutes
            probe_scheduler(args.scheduler)
        except ExecuteError as exc:
            error(str(exc))
            return EXIT_CANNOT_RUN
    targets = _targets(args.files)
    if isinstance(targets, int):
        return targets
    for target in targets:
        problem = simulation_problem(args.duration, args.dt, target.mission) \
            or plant_spec(args).problem(args.dt, target.mission)
        if problem is not None:
            error(f"{target.mission.file}: {problem}")
            return EXIT_CANNOT_RUN
    campaign = Campaign(tuple(targets), args.runs, args.seed, args.duration, args.dt, grid,
                        plant_spec(args))
    out = Path(args.out) if args.out else default_out(targets)
    total = len(targets) * len(campaign.points) * args.runs
    print(f"campaign: {len(targets)} mission(s) x {len(campaign.points)} perturbation "
          f"point(s) x {args.runs} run(s) = {total} runs, recorded in {out / FILE}")
    sys.stdout.flush()
    executor = Serial() if args.workers == 0 else OnDask(args.workers, args.scheduler)
    bar = _Bar()
    try:
        outcome = run_campaign(campaign, out, executor, resume=args.resume, progress=bar,
                               draw=not args.no_figures, tell=_tell)
    except (StoreError, ExecuteError) as exc:
        error(str(exc))
        return EXIT_CANNOT_RUN
    except OSError as exc:  # a full disk: every line written so far is whole in the record
        error(f"cannot write {exc.filename or out}: {exc.strerror or exc}; the finished runs "
              f"are in {out / FILE}: free some space and run the same command with --resume")
        return EXIT_CANNOT_RUN
    except KeyboardInterrupt:
        bar.close()
        print(f"interrupted: the finished runs are in {out / FILE}; the same command with "
              "--resume runs the rest", file=sys.stderr)
        return 130
    finally:
        bar.close()
    _report(outcome)
    return 0 if outcome.ok else EXIT_ERRORS
