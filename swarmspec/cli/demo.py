"""`swarmspec demo MISSION`: lint -> check -> compile -> simulate -> monitor -> figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmspec import locations, pipeline
from swarmspec.cli import check, lint, simulate
from swarmspec.cli.common import (
    EXIT_ERRORS,
    add_command,
    add_duration,
    load,
    simulation_problem,
    unwritable,
)
from swarmspec.cli.output import Output
from swarmspec.codegen import emit
from swarmspec.diagnostics import summary


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "demo", "run the whole pipeline on a mission: lint, check, compile, "
                    "simulate, monitor, figures", run,
                    "example:\n  swarmspec demo specs/paper_case.swarm\n")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--out", metavar="DIR",
                   help="where to write the run and the figures (default: runs/<mission> in "
                        "the user's swarmspec folder, ~/.cache/swarmspec)")
    add_duration(p)


def scenario_for(path: Path) -> Path | None:
    """`specs/scenarios/<mission file stem>.json`, if the mission ships one."""
    candidate = path.parent / "scenarios" / f"{path.stem}.json"
    return candidate if candidate.is_file() else None


def run(args: argparse.Namespace) -> int:
    """The stages in order, each narrated with the command that runs it alone."""
    # text only: the demo narrates, it has no JSON form
    report = Output("demo", quiet=args.quiet, stdin_name=args.stdin_filename)
    if args.out:
        problem = simulate.output_folders_problem(Path(args.out), True)
        if problem is not None:
            return report.cannot_run(problem)
    print(f"\n== lint: swarmspec lint {args.file}")
    checked = load(args.file, report)
    if isinstance(checked, int):
        return checked
    mission = checked.mission
    assert mission is not None
    path = checked.source.name  # standard input by its --stdin-filename
    problem = (None if args.out else simulate.output_folders_problem(
        simulate.default_out(mission), False)) or unwritable(locations.build_dir(), None)
    if problem is not None:
        return report.cannot_run(problem)
    problem = simulation_problem(args.duration, 0.01, mission)
    if problem is not None:
        return report.cannot_run(problem)
    print(f"{path}: ok ({summary(checked.diagnostics)})")
    lint.print_classes(checked)
    print(f"\n== check: swarmspec check {path}")
    result = pipeline.synthesize(checked)
    check.print_report(path, result)
    if not result.realizable or result.strategy is None:
        return EXIT_ERRORS
    name = emit.default_module_name(mission.name)
    module = emit.default_output(name, "python")
    print(f"\n== compile: swarmspec compile {path} -o {module}")
    try:
        artifact = pipeline.compile_controller(mission, result.strategy, out=module,
                                               source_file=path)
    except OSError as exc:
        return report.cannot_run(f"cannot write {module}: {exc.strerror or exc}; a {module} "
                                 "that was there is unchanged (free some space, or set "
                                 "SWARMSPEC_HOME to another folder)")
    print(f"wrote {artifact.path} ({len(artifact.text.encode('utf-8')) / 1024:.1f} KiB)")
    scenario = scenario_for(Path(args.file))
    out = Path(args.out) if args.out else simulate.default_out(mission)
    print(f"\n== simulate {args.duration:g} s"
          + (f" with the scenario {scenario}" if scenario else " with random inputs")
          + ", monitor, figures")
    env = simulate.environment(scenario, 0, mission, report)
    if isinstance(env, int):
        return env
    code = simulate.simulate_and_report(mission, result.strategy, env, out,
                                        duration=args.duration, dt=0.01, plot=True, gif=True)
    print(f"\nThe controller module is {module}: copy it to the robot's computer (it needs "
          "numpy, casadi and scipy) and use\n"
          f"  ctl = {name}.Controller(); ctl.reset(positions, inputs); "
          "u = ctl.step(positions, inputs)")
    print(f"Figures and the recorded run are in {out}/ (run.png, strip.png, abstract.png, "
          "run.gif, report.json).")
    return code
