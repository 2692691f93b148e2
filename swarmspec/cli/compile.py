"""`swarmspec compile MISSION`: write the standalone controller module (or JSON artifact)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from swarmspec import files, locations, pipeline
from swarmspec.cli.common import (
    EXIT_OK,
    STDIN,
    add_command,
    realizable,
    unwritable,
    warn_if_vacuous,
)
from swarmspec.cli.output import Output, envelope
from swarmspec.codegen import emit

EXAMPLES = """\
examples:
  swarmspec compile specs/paper_case.swarm
  swarmspec compile specs/paper_case.swarm -o robot/ctl.py --name ctl
  swarmspec compile specs/paper_case.swarm -o - > ctl.py   # standard output
  swarmspec compile specs/paper_case.swarm --format json   # the JSON artifact; stdout: one
                                                           # document (docs/cli-output.schema.json)
exit status: 0 written, 1 errors or unrealizable (nothing written), 2 cannot run
"""


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "compile", "write the standalone controller module of a mission", run,
                    EXAMPLES)
    p.add_argument("file", metavar="MISSION")
    p.add_argument("-o", "--output", metavar="OUT",
                   help="output file, written atomically, never read (default: <mission>.py "
                        "or .json in the user's swarmspec build folder, "
                        "~/.cache/swarmspec/build); - for standard output; the mission "
                        "itself, a folder or a device is refused")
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


STDOUT = "-"
"""`-o -`: the module on standard output."""


def output_problem(args: argparse.Namespace) -> str | None:
    """Why `-o` (or the default output's folder) cannot be written, asked before any work:
    the mission itself (by any name: `./m.swarm`, a symbolic or a hard link), a folder or a
    special file (a device, a pipe: swarmspec writes a temporary file beside the output and
    renames it over, which only a regular file allows), a folder that cannot be written;
    None when it can. `-o` is never read."""
    if args.output is None:
        return unwritable(locations.build_dir(), None, "-o FILE")
    if args.output == STDOUT:
        if args.format == "json":
            return ("-o - writes the artifact to standard output, but --format json prints "
                    "its one JSON document there; give -o FILE")
        return None
    target = Path(args.output)
    if args.file != STDIN and files.same_file(args.file, target):
        suffix = ".json" if args.format == "json" else ".py"
        other = Path(args.file).with_suffix(suffix)
        if files.same_file(args.file, other):
            other = Path(args.file).with_name(f"ctl{suffix}")
        return (f"-o {args.output} is the mission file {args.file} itself: its module would "
                f"overwrite the mission; give another output, e.g. -o {other}")
    found = files.not_regular(target)
    if found == "folder":
        inside = target / f"{Path(args.file).stem if args.file != STDIN else 'ctl'}" \
            f"{'.json' if args.format == 'json' else '.py'}"
        return f"-o {args.output} is a folder; give a file in it, e.g. -o {inside}"
    if found is not None:
        return (f"-o {args.output} is a {found}, not a regular file: swarmspec writes its "
                "output to a temporary file beside it and renames it over, which only a "
                "regular file allows; give a file path, or -o - for standard output")
    problem = files.output_file_problem(target)
    return None if problem is None else f"-o {args.output}: {problem}; choose another -o"


def write_stdout(text: str, out: Output) -> int | None:
    """The module on standard output; an exit code if it cannot be written."""
    try:
        sys.stdout.write(text)
        sys.stdout.flush()
    except OSError as exc:
        return out.cannot_run(f"cannot write the module to standard output: "
                              f"{exc.strerror or exc}")
    return None


@envelope("compile")
def run(args: argparse.Namespace, out: Output) -> int:
    """Lint, check realizability, synthesize and write the controller module."""
    t0 = time.perf_counter()
    problem = output_problem(args)
    if problem is not None:
        return out.cannot_run(problem)
    done = realizable(args.file, out)
    if isinstance(done, int):
        return done
    checked, result = done
    mission, strategy = checked.mission, result.strategy
    assert mission is not None and strategy is not None
    source = checked.source.name  # standard input by its --stdin-filename
    warn_if_vacuous(source, result)
    name = module_name(args, mission.name, out)
    if isinstance(name, int):
        return name
    if args.output == STDOUT:
        text = emit.render_text(mission, strategy, module_name=name, fmt=args.format,
                                source_file=source)
        failed = write_stdout(text, out)
        if failed is not None:
            return failed
        print(f"{source}: wrote the module to standard output "
              f"({len(text.encode('utf-8')) / 1024:.1f} KiB, strategy of {strategy.size} "
              f"nodes) in {time.perf_counter() - t0:.2f} s", file=sys.stderr)
        return EXIT_OK
    target = Path(args.output) if args.output else emit.default_output(name, args.format)
    try:
        artifact = pipeline.compile_controller(mission, strategy, out=target, module_name=name,
                                               fmt=args.format, source_file=source)
    except OSError as exc:
        return out.cannot_run(f"cannot write {target}: {exc.strerror or exc}; nothing was "
                              f"written, and a {target} that was there is unchanged (free "
                              "some space, or choose another -o)")
    size = len(artifact.text.encode("utf-8"))
    if out.json:
        out.result = {"output": str(target), "module": name, "format": args.format,
                      "bytes": size, "strategy_nodes": strategy.size}
        return EXIT_OK
    print(f"{source}: wrote {target} ({size / 1024:.1f} KiB, strategy of "
          f"{strategy.size} nodes) in {time.perf_counter() - t0:.2f} s")
    if args.format == "python":
        print(f"  {import_hint(target)}")
    return EXIT_OK
