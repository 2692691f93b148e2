"""The front end as one call: read a .swarm file, parse, resolve, lint.

`load` never raises for anything the user wrote; it raises `SourceError`
only when the file cannot be read at all (the CLI's exit code 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from swarmspec.diagnostics import Diagnostic, Span, error, has_errors, sorted_unique
from swarmspec.frontend import lint
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.parser import parse
from swarmspec.frontend.resolve import resolve
from swarmspec.limits import MAX_FILE_BYTES
from swarmspec.mission import Mission
from swarmspec.source import SourceError, SourceFile, read_source, size_text

__all__ = ["FrontEndResult", "SourceError", "SourceFile", "analyse", "load", "load_text",
           "read_source"]


@dataclass(frozen=True)
class FrontEndResult:
    source: SourceFile
    mission: Mission | None
    diagnostics: tuple[Diagnostic, ...]
    tree: sx.File | None = None
    """The syntax tree, when the text parses (for the formatter and the language server)."""

    @property
    def ok(self) -> bool:
        return self.mission is not None and not has_errors(self.diagnostics)


def _only_comments(text: str) -> bool:
    return all(not line.strip() or line.lstrip().startswith("#") for line in text.split("\n"))


def analyse(source: SourceFile) -> FrontEndResult:
    """Parse, resolve and lint text already read."""
    try:
        return _analyse(source)
    except RecursionError:
        # Every known deep shape is rejected with E005 first; this is the last safety net.
        diag = error("E005", "the file nests expressions too deeply to be analysed",
                     Span.point(source.name, 1, 1),
                     suggestion="split deep formulas and long define chains into smaller ones")
        return FrontEndResult(source, None, (diag,))
    except Exception as exc:  # noqa: BLE001 (a bug must not become a traceback for the user)
        diag = error("E000", f"internal error in the front end: {type(exc).__name__}: {exc}",
                     Span.point(source.name, 1, 1),
                     suggestion="this is a bug in swarmspec: please report it with the file")
        return FrontEndResult(source, None, (diag,))


def _analyse(source: SourceFile) -> FrontEndResult:
    if source.text.startswith("\ufeff"):  # a UTF-8 byte-order mark is not part of the text
        source = SourceFile(source.name, source.text[1:])
    if len(source.text) > MAX_FILE_BYTES:
        diag = error("E009", f"the text is {size_text(len(source.text))}; the limit for a "
                             f"mission is {size_text(MAX_FILE_BYTES)}",
                     Span.point(source.name, 1, 1))
        return FrontEndResult(source, None, (diag,))
    if _only_comments(source.text):
        what = "is empty" if not source.text.strip() else "holds only comments"
        diag = error("E010", f"the file {what}: there is no mission in it",
                     Span.point(source.name, 1, 1),
                     suggestion="a mission needs at least 'workspace', 'map', 'swarm', "
                                "'formation' and 'start' (see specs/paper_case.swarm)")
        return FrontEndResult(source, None, (diag,))
    if "\x00" in source.text:
        where = source.text.index("\x00")
        line = source.text.count("\n", 0, where) + 1
        column = where - (source.text.rfind("\n", 0, where) + 1) + 1
        diag = error("E006", "the file contains a NUL byte: it does not look like a text file",
                     Span.point(source.name, line, column))
        return FrontEndResult(source, None, (diag,))
    parsed = parse(source.text, source.name)
    if parsed.tree is None:
        # A syntax error: the rest of the file still gets the semantic checks (not lint's
        # warnings: what they would say about a file with holes in it is mostly noise).
        found = list(parsed.diagnostics)
        if parsed.recovered is not None:
            found += resolve(parsed.recovered, source.text).diagnostics
        return FrontEndResult(source, None, tuple(sorted_unique(found)))
    resolved = resolve(parsed.tree, source.text)
    diagnostics = list(resolved.diagnostics)
    if resolved.mission is not None:
        diagnostics += lint.run(parsed.tree, resolved.mission)
    mission = resolved.mission if not has_errors(diagnostics) else None
    return FrontEndResult(source, mission, tuple(sorted_unique(diagnostics)), parsed.tree)


def load(path: str | Path) -> FrontEndResult:
    return analyse(read_source(path))


def load_text(text: str, name: str = "<input>") -> FrontEndResult:
    return analyse(SourceFile(name, text))
