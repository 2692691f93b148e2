"""Text -> syntax tree, with positioned, friendly syntax errors.

Parsing never raises on bad input: `parse` returns the tree (or None) and a
list of diagnostics. After a syntax error the offending line (or block) is
blanked out and the text parsed again, so one run reports several errors.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from swarmspec import formula as fm
from swarmspec import syntax as sx
from swarmspec.diagnostics import Diagnostic, Span, error

MAX_ERRORS = 25
MAX_NESTING = 100
"""Deepest formula or region-expression nesting accepted (parentheses and operators)."""

_BLOCK_HEADER = re.compile(r"^[ \t]*(swarm|control|legend|map)\b")
_BLOCK_END = re.compile(r"^[ \t]*end\b")


def grammar_text() -> str:
    """The grammar: installed as package data `swarmspec.grammars`, or from the source tree."""
    try:
        return resources.files("swarmspec.grammars").joinpath("swarm.lark").read_text("utf-8")
    except ModuleNotFoundError:
        # Running from a checkout (the repository root on sys.path): grammars/ is a sibling.
        return (Path(__file__).resolve().parent.parent / "grammars" / "swarm.lark").read_text(
            "utf-8")


@functools.cache
def _lark() -> Lark:
    return Lark(grammar_text(), parser="lalr", propagate_positions=True, maybe_placeholders=False)


@dataclass(frozen=True)
class ParseResult:
    tree: sx.File | None
    diagnostics: tuple[Diagnostic, ...]


def parse(text: str, file: str = "<input>") -> ParseResult:
    """Parse `text`; on syntax errors, recover line by line and report each."""
    if not text.endswith("\n"):
        text += "\n"
    diagnostics: list[Diagnostic] = []
    work = text
    while True:
        try:
            tree = _lark().parse(work)
        except UnexpectedInput as exc:
            diag = _syntax_error(exc, work, file)
            if diag in diagnostics or len(diagnostics) >= MAX_ERRORS:
                break
            diagnostics.append(diag)
            blanked = _blank_statement(work, diag.span.line)
            if blanked == work:
                break
            work = blanked
            continue
        if diagnostics:
            return ParseResult(None, tuple(diagnostics))
        too_deep = _nesting_error(tree, file)
        if too_deep:
            return ParseResult(None, (too_deep,))
        return ParseResult(_Builder(file).transform(tree), ())
    return ParseResult(None, tuple(diagnostics))


# --- error recovery ----------------------------------------------------------

def _blank_statement(text: str, line: int) -> str:
    """Replace the statement on `line` with blanks (a whole block if it is a header)."""
    lines = text.split("\n")
    index = min(max(line - 1, 0), len(lines) - 1)
    last = index
    if _BLOCK_HEADER.match(lines[index]):
        last = next((k for k in range(index + 1, len(lines)) if _BLOCK_END.match(lines[k])), index)
    for k in range(index, last + 1):
        lines[k] = " " * len(lines[k])
    return "\n".join(lines)


# --- syntax error messages ---------------------------------------------------

_FRIENDLY = {
    "NAME": "a name",
    "NUMBER": "a number",
    "GLYPH": "a glyph",
    "_NL": "the end of the line",
    "$END": "the end of the file",
    "MAP_BLOCK": "a map",
    "EQ": "'=='",
    "NE": "'!='",
    "TRUE": "'true'",
    "FALSE": "'false'",
}


def _describe_terminal(name: str) -> str:
    if name in _FRIENDLY:
        return _FRIENDLY[name]
    try:
        pattern = _lark().get_terminal(name).pattern
    except KeyError:
        return name
    return f"'{pattern.value}'" if pattern.type == "str" else name.lower()


def _expected_text(expected: set[str]) -> str:
    names = sorted({_describe_terminal(t) for t in expected})
    if len(names) > 8:
        names = names[:8] + ["..."]
    if len(names) == 1:
        return names[0]
    return ", ".join(names[:-1]) + " or " + names[-1]


def _found_text(token: Token) -> str:
    if token.type == "_NL":
        return "the end of the line"
    if token.type == "$END":
        return "the end of the file"
    return f"'{token.value}'"


def _syntax_error(exc: UnexpectedInput, text: str, file: str) -> Diagnostic:
    if isinstance(exc, UnexpectedToken):
        return _unexpected_token(exc, text, file)
    if isinstance(exc, UnexpectedCharacters):
        line, column = exc.line, exc.column
        char = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else ""
        span = Span(file, line, column, line, column + 1)
        if _line_text(text, line).lstrip().startswith("map"):
            return error("E001", "map block is not closed", span,
                         suggestion="end the map with a line holding only 'end'")
        allowed = _expected_text(set(exc.allowed or ()))
        return error("E001", f"unexpected character {char!r}", span,
                     suggestion=f"expected {allowed}" if exc.allowed else None)
    if isinstance(exc, UnexpectedEOF):
        line = text.count("\n") or 1
        return error("E002", "unexpected end of file", Span.point(file, line, 1),
                     suggestion=f"expected {_expected_text(set(exc.expected))}")
    return error("E001", "syntax error", Span.point(file, exc.line, exc.column))


def _line_text(text: str, line: int) -> str:
    lines = text.split("\n")
    return lines[line - 1] if 0 < line <= len(lines) else ""


def _unexpected_token(exc: UnexpectedToken, text: str, file: str) -> Diagnostic:
    token = exc.token
    expected = set(exc.expected)
    if token.type == "$END":
        line = max(text.rstrip("\n").count("\n") + 1, 1)
        span = Span.point(file, line, len(_line_text(text, line)) + 1)
        if "END" in expected or any(_describe_terminal(t) == "'end'" for t in expected):
            return error("E003", "block is not closed before the end of the file", span,
                         suggestion="add a line holding only 'end' after the block's last entry")
        return error("E002", "unexpected end of file", span,
                     suggestion=f"expected {_expected_text(expected)}")
    line = token.line or 1
    column = token.column or 1
    end_column = column + max(len(str(token.value).split("\n")[0]), 1)
    span = Span(file, line, column, line, end_column)
    if token.type == "_NL":
        span = Span.point(file, line, len(_line_text(text, line)) + 1)
        return error("E004", "statement ends too early", span,
                     suggestion=f"expected {_expected_text(expected)}")
    if token.type == "MAP_BLOCK" or str(token.value) == "map":
        return error("E001", "a map block is only allowed at the start of a line", span)
    message = f"unexpected {_found_text(token)}"
    hint = _known_mistake(token, expected)
    return error("E001", message, span, suggestion=hint or f"expected {_expected_text(expected)}")


def _known_mistake(token: Token, expected: set[str]) -> str | None:
    value = str(token.value)
    if value == "=" and ("EQ" in expected or "NE" in expected or "IMPLIES" in expected):
        return "to compare an input with a value write '=='"
    if value in {"&&", "||"}:
        return f"write '{value[0]}' (or '{'and' if value == '&&' else 'or'}')"
    if token.type == "NAME" and "_NL" in expected:
        return "one statement per line: start a new line before this"
    return None


# --- nesting limit ------------------------------------------------------------

def _nesting_error(tree: Tree[Token], file: str) -> Diagnostic | None:
    """Reject absurdly deep formulas before the (recursive) tree builder sees them."""
    stack: list[tuple[Tree[Token] | Token, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, Tree):
            continue
        if depth > MAX_NESTING:
            meta = node.meta
            span = Span(file, meta.line, meta.column, meta.line, meta.column + 1)
            return error("E005", f"expression nested more than {MAX_NESTING} levels deep", span,
                         suggestion="split it into `define` statements")
        stack.extend((child, depth + 1) for child in node.children)
    return None


# --- tree builder -------------------------------------------------------------

def _span(file: str, meta: object) -> Span:
    return Span(file, meta.line, meta.column, meta.end_line, meta.end_column)  # type: ignore[attr-defined]


def _token_span(file: str, token: Token) -> Span:
    return Span(file, token.line or 1, token.column or 1, token.end_line or 1,
                token.end_column or 1)


@v_args(meta=True)
class _Builder(Transformer[Token, sx.File]):
    """One method per grammar rule; each returns a frozen syntax node."""

    def __init__(self, file: str) -> None:
        super().__init__()
        self.file = file

    # tokens
    def NAME(self, token: Token) -> sx.Name:  # noqa: N802 (Lark terminal callback)
        return sx.Name(str(token), _token_span(self.file, token))

    def NUMBER(self, token: Token) -> sx.Number:  # noqa: N802
        return sx.Number(float(token), str(token), _token_span(self.file, token))

    def GLYPH(self, token: Token) -> sx.Glyph:  # noqa: N802
        return sx.Glyph(str(token), _token_span(self.file, token))

    def TRUE(self, token: Token) -> sx.Name:  # noqa: N802
        return sx.Name("true", _token_span(self.file, token))

    def FALSE(self, token: Token) -> sx.Name:  # noqa: N802
        return sx.Name("false", _token_span(self.file, token))

    def MAP_BLOCK(self, token: Token) -> sx.MapStmt:  # noqa: N802
        return _map_rows(self.file, token)

    # statements
    def start(self, meta, children):  # type: ignore[no-untyped-def]
        span = _span(self.file, meta) if not meta.empty else Span(self.file, 1, 1, 1, 1)
        return sx.File(tuple(children), span)

    def mission(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.MissionStmt(c[0], _span(self.file, meta))

    def workspace(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.WorkspaceStmt(c[0], c[1], c[2], _span(self.file, meta))

    def map_block(self, meta, c):  # type: ignore[no-untyped-def]
        return c[0]

    def legend(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.LegendStmt(tuple(c), _span(self.file, meta))

    def legend_entry(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.LegendEntry(c[0], c[1], _span(self.file, meta))

    def region(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionStmt(c[0], c[1], _span(self.file, meta))

    def region_union(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionUnion(c[0], c[1], _span(self.file, meta))

    def region_inter(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionInter(c[0], c[1], _span(self.file, meta))

    def region_complement(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionComplement(c[0], _span(self.file, meta))

    def region_cells(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionCells(tuple(c), _span(self.file, meta))

    def region_rect(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionRect(c[0], c[1], _span(self.file, meta))

    def region_ref(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.RegionRef(c[0], _span(self.file, meta))

    def cell(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.CellRef(c[0], c[1], _span(self.file, meta))

    def point(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.PointLit(c[0], c[1], _span(self.file, meta))

    def swarm(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.BlockStmt("swarm", tuple(c), _span(self.file, meta))

    def control(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.BlockStmt("control", tuple(c), _span(self.file, meta))

    def block_entry(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.BlockEntry(c[0], c[1], _span(self.file, meta))

    def formation(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.FormationStmt(c[0], tuple(c[1:]), _span(self.file, meta))

    def only(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.OnlyStmt(tuple(c[:-1]), c[-1], _span(self.file, meta))

    def input(self, meta, c):  # type: ignore[no-untyped-def]
        domain = c[1]
        initial = c[2] if len(c) > 2 else None
        return sx.InputStmt(c[0], domain, initial, _span(self.file, meta))

    def bool_domain(self, meta, c):  # type: ignore[no-untyped-def]
        return None

    def enum_domain(self, meta, c):  # type: ignore[no-untyped-def]
        return tuple(c)

    def initial(self, meta, c):  # type: ignore[no-untyped-def]
        return c[0]

    def define(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.DefineStmt(c[0], c[1], _span(self.file, meta))

    def start_at(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.StartStmt(c[0], c[1], _span(self.file, meta))

    def assume(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.ClauseStmt("assume", c[0], _span(self.file, meta))

    def guarantee(self, meta, c):  # type: ignore[no-untyped-def]
        return sx.ClauseStmt("guarantee", c[0], _span(self.file, meta))

    # formulas
    def iff(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Iff(c[0], c[1], _span(self.file, meta))

    def implies(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Implies(c[0], c[1], _span(self.file, meta))

    def or_(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Or(c[0], c[1], _span(self.file, meta))

    def and_(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.And(c[0], c[1], _span(self.file, meta))

    def not_(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Not(c[0], _span(self.file, meta))

    def next(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Next(c[0], _span(self.file, meta))

    def always(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Always(c[0], _span(self.file, meta))

    def eventually(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Eventually(c[0], _span(self.file, meta))

    def atom(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Atom(c[0].text, c[0].span)

    def compare(self, meta, c):  # type: ignore[no-untyped-def]
        name, op, value = c
        return fm.Compare(name.text, str(op), value.text, _span(self.file, meta), value.span)

    def true(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Const(True, c[0].span)

    def false(self, meta, c):  # type: ignore[no-untyped-def]
        return fm.Const(False, c[0].span)


def _map_rows(file: str, token: Token) -> sx.MapStmt:
    """Split a MAP_BLOCK token into rows of glyphs with exact positions."""
    lines = str(token).split("\n")
    first_line = token.line or 1
    rows: list[sx.MapRow] = []
    for k, text in enumerate(lines[1:-1], start=1):
        line = first_line + k
        columns = tuple(col + 1 for col, ch in enumerate(text) if not ch.isspace())
        if columns:
            glyphs = "".join(text[col - 1] for col in columns)
            span = Span(file, line, columns[0], line, columns[-1] + 1)
            rows.append(sx.MapRow(glyphs, columns, span))
    return sx.MapStmt(tuple(rows), _token_span(file, token))
