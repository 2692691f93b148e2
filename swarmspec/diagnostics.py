"""Diagnostics: one type, one renderer, one JSON form.

Every stage reports problems as `Diagnostic` values instead of raising; the
CLI collects them, sorts them by position and renders them like rustc/ruff::

    mission.swarm:12:8: error[E203]: unknown region 'gaol'
       |
    12 | start gaol vertical
       |       ^^^^
       = help: did you mean 'goal'?
"""

from __future__ import annotations

import enum
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True, order=True)
class Span:
    """A region of a source file: 1-based lines and columns, end exclusive."""

    file: str
    line: int
    column: int
    end_line: int
    end_column: int

    @staticmethod
    def point(file: str, line: int, column: int) -> Span:
        return Span(file, line, column, line, column + 1)

    def to_json(self) -> dict[str, object]:
        return {
            "file": self.file,
            "line": self.line,
            "column": self.column,
            "end_line": self.end_line,
            "end_column": self.end_column,
        }


class Severity(enum.Enum):
    ERROR = "error"
    WARNING = "warning"
    INFO = "info"


@dataclass(frozen=True)
class Note:
    """A secondary message, optionally pointing at another place."""

    message: str
    span: Span | None = None


@dataclass(frozen=True)
class Diagnostic:
    severity: Severity
    code: str
    message: str
    span: Span
    notes: tuple[Note, ...] = ()
    suggestion: str | None = None

    @property
    def is_error(self) -> bool:
        return self.severity is Severity.ERROR

    def sort_key(self) -> tuple[object, ...]:
        return (self.span.file, self.span.line, self.span.column, self.code, self.message)

    def to_json(self) -> dict[str, object]:
        return {
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
            "span": self.span.to_json(),
            "notes": [
                {"message": n.message, "span": n.span.to_json() if n.span else None}
                for n in self.notes
            ],
            "suggestion": self.suggestion,
        }


def error(code: str, message: str, span: Span, *, notes: Sequence[Note] = (),
          suggestion: str | None = None) -> Diagnostic:
    return Diagnostic(Severity.ERROR, code, message, span, tuple(notes), suggestion)


def warning(code: str, message: str, span: Span, *, notes: Sequence[Note] = (),
            suggestion: str | None = None) -> Diagnostic:
    return Diagnostic(Severity.WARNING, code, message, span, tuple(notes), suggestion)


def info(code: str, message: str, span: Span, *, notes: Sequence[Note] = (),
         suggestion: str | None = None) -> Diagnostic:
    return Diagnostic(Severity.INFO, code, message, span, tuple(notes), suggestion)


def has_errors(diagnostics: Iterable[Diagnostic]) -> bool:
    return any(d.is_error for d in diagnostics)


def sorted_unique(diagnostics: Iterable[Diagnostic]) -> list[Diagnostic]:
    """Sort by position and drop exact duplicates (keeps the first)."""
    seen: set[Diagnostic] = set()
    out: list[Diagnostic] = []
    for d in sorted(diagnostics, key=Diagnostic.sort_key):
        if d not in seen:
            seen.add(d)
            out.append(d)
    return out


@dataclass
class SourceFile:
    """The text of one source file, split into lines for rendering."""

    name: str
    text: str
    lines: list[str] = field(init=False)

    def __post_init__(self) -> None:
        # Split on "\n" only, as the parser counts lines: `str.splitlines` would also break
        # at form feeds, U+2028 and other characters the parser treats as ordinary ones.
        self.lines = [line.removesuffix("\r") for line in self.text.split("\n")]

    def line(self, number: int) -> str | None:
        if 1 <= number <= len(self.lines):
            return self.lines[number - 1]
        return None


_MAX_SHOWN_LINE = 200


def _excerpt(source: SourceFile | None, span: Span, gutter: int) -> list[str]:
    if source is None or span.file != source.name:
        return []
    text = source.line(span.line)
    if text is None:
        return []
    text = text.expandtabs(1)
    start = max(span.column - 1, 0)
    if span.end_line == span.line:
        end = max(span.end_column - 1, start + 1)
    else:
        end = max(len(text), start + 1)
    if len(text) > _MAX_SHOWN_LINE:
        # Keep the marked part visible in very long lines (e.g. huge map rows).
        lo = max(0, start - 40)
        text = ("..." if lo else "") + text[lo:lo + _MAX_SHOWN_LINE] + "..."
        shift = lo - (3 if lo else 0)
        start, end = start - shift, min(end - shift, len(text))
    pad = " " * gutter
    return [
        f"{pad} |",
        f"{span.line:>{gutter}} | {text}",
        f"{pad} | " + " " * start + "^" * max(end - start, 1),
    ]


def render(diagnostic: Diagnostic, source: SourceFile | None = None) -> str:
    """Human rendering: header, source line with carets, notes, help."""
    s = diagnostic.span
    head = f"{s.file}:{s.line}:{s.column}: {diagnostic.severity.value}[{diagnostic.code}]: " \
           f"{diagnostic.message}"
    gutter = max(len(str(s.line)), 1)
    out = [head, *_excerpt(source, s, gutter)]
    pad = " " * gutter
    for note in diagnostic.notes:
        where = f"{note.span.file}:{note.span.line}:{note.span.column}: " if note.span else ""
        out.append(f"{pad} = note: {where}{note.message}")
    if diagnostic.suggestion:
        out.append(f"{pad} = help: {diagnostic.suggestion}")
    return "\n".join(out)


def render_all(diagnostics: Iterable[Diagnostic], source: SourceFile | None = None) -> str:
    return "\n\n".join(render(d, source) for d in diagnostics)


def render_json(diagnostics: Iterable[Diagnostic]) -> str:
    """One JSON object per line, keys in a stable order."""
    return "\n".join(json.dumps(d.to_json(), sort_keys=True) for d in diagnostics)


def summary(diagnostics: Sequence[Diagnostic]) -> str:
    errors = sum(d.severity is Severity.ERROR for d in diagnostics)
    warnings = sum(d.severity is Severity.WARNING for d in diagnostics)

    def plural(n: int, word: str) -> str:
        return f"{n} {word}{'' if n == 1 else 's'}"

    return f"{plural(errors, 'error')}, {plural(warnings, 'warning')}"
