"""`swarmspec fmt [--check] [--diff] FILE...|-`: lay .swarm files out the one canonical way."""

from __future__ import annotations

import argparse
import difflib
import sys
from pathlib import Path

from swarmspec import files
from swarmspec.cli.common import (
    EXIT_CANNOT_RUN,
    EXIT_ERRORS,
    EXIT_OK,
    STDIN,
    add_command,
    add_format,
    display_name,
    expand,
    read_input,
)
from swarmspec.cli.output import Output, envelope
from swarmspec.diagnostics import summary
from swarmspec.frontend.formatter import Formatted, FormatterBug, format_source
from swarmspec.source import SourceError

EXAMPLES = """\
examples:
  swarmspec fmt specs/paper_case.swarm        # rewrite the file in place
  swarmspec fmt --check specs/                # CI: exit 1 if a file would change
  swarmspec fmt --diff mission.swarm          # show what would change, write nothing
  swarmspec fmt - < mission.swarm             # formatted text on stdout
exit status: 0 done (or, with --check, nothing to change), 1 a file would change (--check)
or does not parse, 2 a file cannot be read
"""

_BOM = b"\xef\xbb\xbf"


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = add_command(sub, "fmt", "lay .swarm files out the canonical way (comments and meaning "
                    "kept)", run, EXAMPLES)
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="a .swarm file, a directory of them, or - for standard input")
    p.add_argument("--check", action="store_true",
                   help="write nothing; exit 1 if a file is not formatted")
    p.add_argument("--diff", action="store_true",
                   help="write nothing; print a unified diff of the changes on stdout")
    add_format(p)


@envelope("fmt")
def run(args: argparse.Namespace, out: Output) -> int:
    statuses = [format_one(path, args, out) for path in expand(args.files)]
    failing = {"refused": EXIT_CANNOT_RUN, "errors": EXIT_ERRORS,
               "would_reformat": EXIT_ERRORS if args.check else EXIT_OK}
    changed = sum(s in ("reformatted", "would_reformat") for s in statuses)
    unchanged = statuses.count("unchanged")
    failed = sum(s in ("refused", "errors") for s in statuses)
    if out.text and (changed or unchanged) and (args.check or args.diff or STDIN not in args.files):
        verb = "would be reformatted" if args.check or args.diff else "reformatted"
        print(f"{_files(changed)} {verb}, {_files(unchanged)} already formatted"
              + (f", {failed} could not be formatted" if failed else ""), file=sys.stderr)
    return max((failing.get(s, EXIT_OK) for s in statuses), default=EXIT_OK)


def _files(n: int) -> str:
    return f"{n} file{'' if n == 1 else 's'}"


def format_one(path: str, args: argparse.Namespace, out: Output) -> str:
    """Format one file (or standard input), recorded in `out`; its status."""
    try:
        source = read_input(path, args.stdin_filename)
    except SourceError as exc:
        out.refuse_file(display_name(path, args.stdin_filename), str(exc))
        return "refused"
    try:
        result = format_source(source)
    except FormatterBug as exc:
        out.refuse_file(source.name, f"{source.name}: internal error in the formatter: {exc}; "
                                     "the file was left as it is (please report it)")
        return "refused"
    if result.text is None:
        return _not_parsed(result, out)
    diff = _diff(result) if args.diff and result.changed else None
    if path == STDIN and not (args.check or args.diff):
        status = "reformatted" if result.changed else "unchanged"
        out.add_file(source.name, status, formatted=result.text, diff=None)
        if out.text:
            sys.stdout.write(result.text)
        return status
    if not result.changed:
        out.add_file(source.name, "unchanged", formatted=None, diff=None)
        return "unchanged"
    if args.check or args.diff:
        out.add_file(source.name, "would_reformat", formatted=None, diff=diff)
        if out.text and diff is not None:
            sys.stdout.write(diff)
        elif out.text:
            print(f"would reformat {source.name}", file=sys.stderr)
        return "would_reformat"
    try:
        write_back(Path(path), result.text)
    except OSError as exc:
        out.refuse_file(path, f"{path}: cannot write the file ({exc.strerror})")
        return "refused"
    out.add_file(source.name, "reformatted", formatted=None, diff=None)
    if out.text:
        print(f"reformatted {source.name}", file=sys.stderr)
    return "reformatted"


def _not_parsed(result: Formatted, out: Output) -> str:
    """A file with syntax errors is left as it is, in one line that points at its first
    syntax error (`E0xx`: what stops the formatter; `lint` lists every error: a formatter is
    no place for all the errors of every file)."""
    name = result.source.name
    out.add_file(name, "errors", result.diagnostics, formatted=None, diff=None)
    if out.text:
        first = min(result.diagnostics, default=None, key=lambda d: (
            not d.code.startswith("E0"), d.span.line, d.span.column))
        where = name if first is None else f"{first.span.file}:{first.span.line}:" \
                                            f"{first.span.column}"
        what = "" if first is None else f" error[{first.code}] {first.message};"
        print(f"{where}: not formatted:{what} {summary(result.diagnostics)} in all "
              f"(fix them first: 'swarmspec lint {name}' shows each)", file=sys.stderr)
    return "errors"


def _diff(result: Formatted) -> str:
    assert result.text is not None
    name = result.source.name
    return "".join(difflib.unified_diff(
        result.source.text.splitlines(keepends=True), result.text.splitlines(keepends=True),
        f"{name}\t(original)", f"{name}\t(formatted)"))


def write_back(path: Path, text: str) -> None:
    """Replace the file's text in one step (a crash leaves the old or the new file, never
    half of one), keeping its permissions and a UTF-8 byte-order mark it had."""
    with path.open("rb") as fh:
        bom = fh.read(len(_BOM)) == _BOM
    files.write_bytes(path, (_BOM if bom else b"") + text.encode("utf-8"))
