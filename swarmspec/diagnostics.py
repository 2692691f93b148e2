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
from dataclasses import dataclass
from typing import TYPE_CHECKING

from swarmspec import limits

if TYPE_CHECKING:  # only in annotations: source.py stays free of diagnostics
    from swarmspec.source import SourceFile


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


_MAX_SHOWN_LINE = 200


def _excerpt(source: SourceFile | None, span: Span, gutter: int) -> list[str]:
    if source is None or span.file != source.name:
        return []
    text = source.line(span.line)
    if text is None:
        return []
    # One column per character, as the parser counts them: a tab becomes one space, and
    # control characters (NUL, escape sequences...) are shown as U+FFFD, never sent raw.
    text = "".join(ch if ch.isprintable() else " " if ch == "\t" else "\ufffd" for ch in text)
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


CODES: dict[str, str] = {
    # E0xx: the text cannot be parsed
    "E000": "internal error: a bug in swarmspec (never expected; please report it)",
    "E001": "syntax error: an unexpected word, symbol or character",
    # (E002 is not used.)
    "E003": "a block (map, legend, swarm, control) is not closed by 'end'",
    "E004": "a statement ends too early: something is missing at the end of the line",
    "E005": f"an expression is nested more than {limits.MAX_NESTING} levels deep",
    "E006": "the file contains a NUL byte: it is not a text file",
    "E007": "a line does not start with a statement keyword",
    "E008": "a parenthesis is opened but never closed",
    "E009": f"the text is larger than the {limits.MAX_FILE_BYTES // 2**20} MB limit",
    "E010": "the file is empty or holds only comments",
    "E011": f"more than {limits.MAX_TOKENS:,} words and symbols outside the map",
    # E1xx: statements and blocks
    "E101": "a required statement or block is missing",
    "E102": "a statement that may appear once appears twice",
    "E103": "unknown key in a swarm or control block",
    "E104": "a key is given twice in a block",
    "E105": "a key has a value of the wrong kind",
    "W101": "no 'mission' statement: the name is taken from the file name",
    # E2xx: names
    "E201": "duplicate name (or a name clashing with the built-in 'obstacle')",
    "E202": "a reserved word used as a name",
    "E203": "unknown region, or a name of another kind where a region is expected",
    "E204": "unknown formation",
    "E205": "unknown name in a formula",
    "E207": "a value that is not in the enumerated input's domain",
    "E208": "a bool input compared with a value",
    "E209": "something other than an input compared with a value",
    "E210": "an enumerated input used as a bool",
    "E211": "a define or region defined in terms of itself",
    "E212": "an input's initial value is not one of its values",
    "E213": ("defines using defines (or regions using regions) more than "
             f"{limits.MAX_DEFINE_DEPTH} levels deep"),
    "E214": (f"a formula of more than {limits.MAX_EXPANDED_SIZE:,} operators and atoms once "
             "its defines are expanded"),
    "E215": (f"a game of more than {limits.MAX_GAME_STATES:,} abstract states, or an input with "
             f"more than {limits.MAX_INPUT_VALUES:,} values"),
    "W201": "an enumerated input with a single value",
    # E3xx: workspace, map and legend
    "E301": "a map row of the wrong width",
    "E302": "a map with the wrong number of rows",
    "E303": "a map glyph that is not in the legend",
    "E304": "a cell outside the grid",
    "E305": "a workspace size that is not positive",
    "E306": f"a grid of more than {limits.MAX_CELLS:,} cells",
    "E307": "an invalid legend glyph",
    "E308": "a glyph given twice in the legend",
    "E309": f"a cell size outside {limits.MIN_CELL_SIZE:g}..{limits.MAX_CELL_SIZE:g} metres",
    "W301": "a legend glyph that does not appear in the map",
    # E4xx: swarm, formations and numbers
    "E401": "a formation with the wrong number of offsets",
    "E402": "a formation whose robots are closer than 'separation'",
    "E404": "a parameter out of range",
    "E405": "a number too large to be represented",
    "E406": "a whole number expected",
    "E410": ("a formation reaching farther than "
             f"{limits.MAX_FORMATION_EXTENT} cells from its centroid"),
    "E407": "a goal_tolerance that lets the centroid 'reach' a cell from outside it",
    "W401": "'separation' smaller than two robot radii",
    "W402": "formation offsets that are not centred on the centroid",
    "W403": "a settle_time below what a one-cell move needs for its fixed-time certificate",
    "W404": "a max_barrier_rate above what the declared control_period or velocity_lag allows",
    "W405": "a settle_time the declared velocity_lag makes too short",
    "W406": "a position_noise too large for goal_tolerance or formation_tolerance",
    "W407": "a max_accel too low to reach max_speed within settle_time",
    "W408": "a formation that fills its cell to the edge, with no room for position error",
    "W409": "two formations the formation_tolerance cannot tell apart",
    # E5xx: start and only
    "E501": "the start is on an obstacle",
    "E503": "the start region has no cells",
    "E505": "the start formation is not allowed by an 'only' rule",
    # E6xx: GR(1)
    "E601": "'eventually always' (persistence) is not GR(1)",
    "E602": "'next' nested inside 'next'",
    "E603": "an assumption says what the swarm does next",
    "E604": "a temporal operator inside 'always eventually'",
    "E605": "'eventually' where GR(1) does not allow it (lone, under a boolean, until-like)",
    "E606": "'next' outside 'always'",
    "E608": "'always' inside 'always'",
    "E609": "an initial assumption that constrains the swarm",
    "E610": "assumptions no run keeps (the liveness guarantees then ask nothing)",
    # W7xx / I7xx: lint
    "W701": "a region that is declared but never used",
    "W702": "a formation that fits in no free cell of the map",
    "W703": "a region that lies entirely on obstacles",
    "W704": "a define that is never used",
    "W705": "a region with no cells",
    "W706": "an input used in no assumption or guarantee (it multiplies the game)",
    "W707": "a liveness guarantee already met by an assumption or by staying at the start",
    "W708": "an assumption the swarm's own state can make false",
    "W709": "an 'only' rule under which no allowed formation fits some cell of its region",
    "W710": "a liveness guarantee that holds in no state the start can reach",
    "W711": "assumptions the swarm can force the environment to break (not well-separated)",
    "I701": "a guarantee that holds by construction (the swarm never enters obstacles)",
    "I702": "a guarantee that is always true",
}
"""Every diagnostic code with a one-line description (documented in docs/diagnostics.md)."""
