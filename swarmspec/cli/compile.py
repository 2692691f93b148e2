"""`swarmspec compile MISSION`: write the standalone controller module (or JSON artifact)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from swarmspec import pipeline
from swarmspec.cli.common import EXIT_OK, add_command, realizable, warn_if_vacuous
from swarmspec.cli.output import Output, envelope
from swarmspec.codegen import emit

EXAMPLES = """\
examples:
  swarmspec compile specs/paper_case.swarm
  swarmspec compile specs/paper_case.swarm -o robot/ctl.py --name ctl
  swarmspec compile specs/paper_case.swarm --format json   # the JSON artifact; stdout: one
                                                           # document (docs/cli-output.schema.json)
exit status: 0 written, 1 errors or unrealizable (nothing written), 2 cannot run
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "compile", "write the standalone controller module of a mission", run,
                    EXAMPLES)
    p.add_argument("file", metavar="MISSION")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="output file (default: <mission>.py or .json in the user's swarmspec "
                        "build folder, ~/.cache/swarmspec/build)")
    p.add_argument("--name", help="module name (default: the mission name)")
    p.add_argument("--format", choices=("python", "json"), default="python",
                   help="python (default): the controller module; json: the JSON artifact, and "
                        "one JSON document on stdout")


def module_name(args: argparse.Namespace, mission_name: str, out: Output) -> str | int:
    """The module name: --name, else the stem of -o (the name `import` will use) if it is a
    good one, else the mission's; an exit code if --name is unusable. A mission name that
    would not import is replaced by a safe one, with a note saying why."""
    if args.name:
        try:
            return emit.check_module_name(args.name)
        except emit.ModuleNameError as exc:
            return out.cannot_run(f"--name: {exc}")
    target = Path(args.output) if args.output else None
    if target is not None and target.suffix == ".py" and \
            emit.module_name_problem(target.stem) is None:
        return target.stem
    name = emit.default_module_name(mission_name)
    if name != mission_name:
        print(f"note: {emit.module_name_problem(mission_name)}; the module is named '{name}' "
              "(set it with --name)", file=sys.stderr)
    return name


def import_hint(out: Path) -> str:
    """How to use the written module, or why its file name does not allow `import`."""
    problem = emit.module_name_problem(out.stem) if out.suffix == ".py" else \
        "it does not end in .py"
    if problem is None:
        return (f"use it: import sys; sys.path.insert(0, {str(out.parent)!r}); "
                f"import {out.stem} as m; ctl = m.Controller()")
    return (f"note: 'import' cannot load this file: {problem}; name it e.g. "
            f"{str(out.with_name('ctl.py'))!r} (or load it with importlib)")


@envelope("compile")
def run(args: argparse.Namespace, out: Output) -> int:
    """Lint, check realizability, synthesize and write the controller module."""
    t0 = time.perf_counter()
    done = realizable(args.file, out)
    if isinstance(done, int):
        return done
    checked, result = done
    mission, strategy = checked.mission, result.strategy
    assert mission is not None and strategy is not None
    warn_if_vacuous(args.file, result)
    name = module_name(args, mission.name, out)
    if isinstance(name, int):
        return name
    target = Path(args.output) if args.output else emit.default_output(name, args.format)
    try:
        artifact = pipeline.compile_controller(mission, strategy, out=target, module_name=name,
                                               fmt=args.format, source_file=args.file)
    except OSError as exc:
        return out.cannot_run(f"cannot write {target}: {exc.strerror}")
    size = len(artifact.text.encode("utf-8"))
    if out.json:
        out.result = {"output": str(target), "module": name, "format": args.format,
                      "bytes": size, "strategy_nodes": strategy.size}
        return EXIT_OK
    print(f"{args.file}: wrote {target} ({size / 1024:.1f} KiB, strategy of "
          f"{strategy.size} nodes) in {time.perf_counter() - t0:.2f} s")
    if args.format == "python":
        print(f"  {import_hint(target)}")
    return EXIT_OK
