"""What every command shares: exit codes, reading a mission (or standard input), printing
diagnostics, loading a mission."""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from swarmspec import files, locations, pipeline
from swarmspec.cli.output import EXIT_CANNOT_RUN, EXIT_ERRORS, EXIT_OK, Output, error
from swarmspec.controller.params import Param
from swarmspec.diagnostics import Diagnostic, Severity, render_all, summary
from swarmspec.limits import MAX_SIMULATED_VALUATIONS, MAX_SIMULATION_STEPS
from swarmspec.mission import Mission
from swarmspec.source import (
    STDIN,
    STDIN_NAME,
    SourceError,
    SourceFile,
    read_source,
    read_stream,
    stdin,
)

if TYPE_CHECKING:
    from swarmspec.synthesis import SynthesisResult

__all__ = ["DT", "DURATION", "EXIT_CANNOT_RUN", "EXIT_ERRORS", "EXIT_OK", "SEED", "STDIN",
           "add_command", "add_dt", "add_duration", "add_format", "display_name", "error", "expand",
           "in_range", "load", "print_why", "read_input", "realizable", "shown",
           "simulation_problem", "synthesized", "unwritable", "warn_if_vacuous"]


def in_range(param: Param) -> Callable[[str], float]:
    """An argparse `type`: a finite number (a whole one for an "integer" `param`) within the
    range of `param` (the same `Param` the QP parameters use), else argparse's error naming
    the option and the range, exit code 2."""
    def parse(text: str) -> float:
        try:
            value: float = int(text) if param.kind == "integer" else float(text)
        except ValueError:
            what = "a whole number" if param.kind == "integer" else "a number"
            raise argparse.ArgumentTypeError(f"must be {what}, not {text!r}") from None
        problem = param.problem(value)
        if problem is not None:
            raise argparse.ArgumentTypeError(f"{problem}, not {text}")
        return value

    return parse


DURATION = Param(None, "simulated time", unit="s", minimum=0.0, exclusive=True,
                 maximum=86_400.0)
DT = Param(None, "integration step", unit="s", minimum=0.0, exclusive=True, maximum=1.0)
SEED = Param(None, "seed of the random environment", kind="integer", minimum=0,
             maximum=2**32 - 1)


def add_format(p: argparse.ArgumentParser, text: str = "text (default)") -> None:
    """`--format text|json`: `text` is described by `text`, json is one document."""
    p.add_argument("--format", choices=("text", "json"), default="text",
                   help=f"{text} or json (one document, docs/cli-output.schema.json)")


def add_duration(p: argparse.ArgumentParser, what: str = "simulated seconds") -> None:
    """`--duration S` (simulate, demo, campaign)."""
    p.add_argument("--duration", type=in_range(DURATION), default=60.0, metavar="S",
                   help=f"{what} ({DURATION.range_text()}, at least one settle_time; "
                        "default 60)")


def add_dt(p: argparse.ArgumentParser, what: str = "integration step in seconds") -> None:
    """`--dt S` (simulate, campaign)."""
    p.add_argument("--dt", type=in_range(DT), default=0.01, metavar="S",
                   help=f"{what} ({DT.range_text()}; default 0.01)")


def simulation_problem(duration: float, dt: float, mission: Mission) -> str | None:
    """Why the mission cannot be simulated, or `duration` at `dt` is no run to judge it by,
    or None."""
    valuations = math.prod(len(i.domain) for i in mission.inputs)
    if valuations > MAX_SIMULATED_VALUATIONS:
        where = next(i.span for k, i in enumerate(mission.inputs)
                     if math.prod(len(j.domain) for j in mission.inputs[:k + 1])
                     > MAX_SIMULATED_VALUATIONS)
        return (f"{where.file}:{where.line}:{where.column}: the simulator lists every input "
                f"valuation, and this mission has "
                f"{valuations:,} (the limit is {MAX_SIMULATED_VALUATIONS:,}): `check` and "
                "`compile` handle it, but drive the compiled controller from your own "
                "environment, or simulate a variant with fewer inputs")
    settle = mission.params.settle_time
    if duration < settle:
        return (f"--duration {duration:g} s is shorter than one abstract step (settle_time "
                f"{settle:g} s): such a run shows nothing of the mission; give at least "
                f"--duration {settle:g}")
    if dt > duration:
        return f"--dt {dt:g} s is longer than --duration {duration:g} s"
    steps = round(duration / dt)
    if steps > MAX_SIMULATION_STEPS:
        return (f"--duration {duration:g} s at --dt {dt:g} s is {steps:,} steps; the limit is "
                f"{MAX_SIMULATION_STEPS:,} (a larger --dt or a shorter run)")
    return None


def unwritable(folder: Path, option: str | None, fix: str = "") -> str | None:
    """Why the command could not write its files in `folder`, the folder given with
    `option` (`--out`), or, with None, a default folder under the user's swarmspec folder
    (`fix` names the option that chooses another); None when it can. Commands ask before
    any work, so an unwritable folder costs no run (`files.folder_problem`)."""
    problem = files.folder_problem(folder)
    if problem is None:
        return None
    if option is not None:
        return f"{option} {folder}: {problem}; choose another {option}"
    return (f"cannot write {folder} (a default folder, under {locations.home()}): {problem}; "
            "set SWARMSPEC_HOME to a writable folder" + (f" or give {fix}" if fix else ""))


def display_name(path: str, stdin_name: str | None = None) -> str:
    """How `path` is named in messages: standard input as `--stdin-filename` or <stdin>."""
    return (stdin_name or STDIN_NAME) if path == STDIN else path


def read_input(path: str, stdin_name: str | None = None) -> SourceFile:
    """The mission at `path`, or on standard input for `-`; `SourceError` if it cannot be read."""
    if path == STDIN:
        name = display_name(path, stdin_name)
        return read_stream(stdin(name), name)
    return read_source(path)


def expand(paths: Sequence[str]) -> Iterator[str]:
    """The files named, a directory standing for the .swarm files under it (sorted)."""
    for path in paths:
        p = Path(path)
        found = sorted(p.rglob("*.swarm")) if path != STDIN and p.is_dir() else []
        if found:
            yield from (str(f) for f in found)
        else:
            yield path  # a file, `-`, or a directory without missions (refused when read)


def shown(diagnostics: Sequence[Diagnostic], out: Output) -> tuple[Diagnostic, ...]:
    """The diagnostics a command reports: with `--quiet`, all but the info-level ones."""
    return tuple(d for d in diagnostics if not (out.quiet and d.severity is Severity.INFO))


def print_diagnostics(checked: pipeline.Checked, out: Output) -> None:
    found = shown(checked.diagnostics, out)
    if out.json:
        out.add_file(checked.source.name, "ok" if checked.ok else "errors", found)
    elif found:
        print(render_all(found, checked.source), file=sys.stderr)


def load(path: str, out: Output, stdin_name: str | None = None, assumptions: bool = False
         ) -> pipeline.Checked | int:
    """Lint a mission (`-`: standard input, named `stdin_name` or `out.stdin_name`) and
    report its diagnostics (with `assumptions`, also those of `pipeline.check_assumptions`);
    an exit code if it cannot go on."""
    stdin_name = stdin_name or out.stdin_name
    try:
        source = read_input(path, stdin_name)
    except SourceError as exc:
        return out.refuse_file(display_name(path, stdin_name), str(exc))
    checked = pipeline.lint_source(source)
    if assumptions:
        checked = pipeline.check_assumptions(checked)
    print_diagnostics(checked, out)
    if not checked.ok:
        if out.text:
            print(f"{source.name}: {summary(checked.diagnostics)}", file=sys.stderr)
        return EXIT_ERRORS
    return checked


def print_why(result: SynthesisResult, out: TextIO) -> None:
    """Why a mission is unrealizable, pointing at the culprit guarantees."""
    why = result.explanation
    assert why is not None
    print(f"  why: {why.message}", file=out)
    if why.core:
        print("  a minimal set of guarantees that is already unrealizable:", file=out)
        for c in why.core:
            print(f"    {c.span.file}:{c.span.line}:{c.span.column}: guarantee {c.text}",
                  file=out)


def warn_if_vacuous(path: str, result: SynthesisResult) -> None:
    """A strategy with no admissible start: the initial assumptions contradict each other."""
    if result.strategy is not None and not result.strategy.initial:
        print(f"{path}: warning: no input values satisfy the initial assumptions and the "
              "inputs' declared values, so every run breaks an assumption at the start and the "
              "mission holds only vacuously", file=sys.stderr)


def synthesized(checked: pipeline.Checked, path: str,
                consequence: str) -> SynthesisResult | int:
    """Synthesize; if unrealizable, say so with `consequence` and why, and return exit 1."""
    result = pipeline.synthesize(checked)
    if not result.realizable or result.strategy is None:
        print(f"{path}: unrealizable: {consequence} (run 'swarmspec check {path}')",
              file=sys.stderr)
        print_why(result, sys.stderr)
        return EXIT_ERRORS
    return result


def realizable(path: str, out: Output) -> tuple[pipeline.Checked, SynthesisResult] | int:
    """Lint and synthesize; prints what went wrong and returns an exit code if so."""
    checked = load(path, out)
    if isinstance(checked, int):
        return checked
    result = synthesized(checked, checked.source.name, "no controller was written")
    return result if isinstance(result, int) else (checked, result)


STDIN_NAMED = frozenset({"lint", "fmt", "check", "explain", "compile", "graph", "simulate",
                         "demo"})
"""The commands that read a mission, `-` meaning standard input: `add_command` gives each
`--stdin-filename` (not `play`, whose standard input is the user's moves, nor `campaign`,
whose workers are given each mission's file)."""
QUIET = frozenset({"lint", "check", "explain", "play", "compile", "graph", "simulate", "demo"})
"""The commands that print a mission's diagnostics: `add_command` gives each `--quiet`."""


def add_command(sub: argparse._SubParsersAction[argparse.ArgumentParser], name: str,
                help_text: str, handler: Callable[[argparse.Namespace], int],
                epilog: str = "", description: str | None = None) -> argparse.ArgumentParser:
    """Register a command: its help (and a longer `description`), its examples (`epilog`),
    the function that runs it, and the options every command that reads a mission shares
    (`STDIN_NAMED`, `QUIET`: one place, so that no such command lacks them)."""
    p = sub.add_parser(name, help=help_text, description=description or help_text,
                       epilog=epilog, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.set_defaults(handler=handler)
    if name in STDIN_NAMED:
        p.add_argument("--stdin-filename", metavar="NAME",
                       help=f"the name standard input ({STDIN}) has in messages and outputs "
                            "(default <stdin>)")
    if name in QUIET:
        p.add_argument("-q", "--quiet", action="store_true",
                       help="leave out info-level diagnostics (e.g. I701); warnings and "
                            "errors are always shown")
    return p
