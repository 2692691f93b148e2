"""`swarmspec fmt`: one canonical layout for a .swarm file, its comments and meaning kept.

The layout: statements in the order written, one per line; block entries, map rows and
comments inside blocks indented by two spaces; one space around binary operators, `=`, `:`,
`..` and after commas (cells are written `(c,r)`, formation offsets `(x, y)`); no space inside
parentheses and braces or after the symbolic prefixes `!`, `[]`, `<>`; map glyphs one space
apart; at most one blank line in a row, none at the ends of the file or of a block. The `=`
of consecutive formations, regions, defines and legend entries is aligned, and so are the
comments after code in a paragraph (lines without a blank line between them).

Only layout changes. The words are the parser's own tokens (`frontend/tokens.py`), written
back as spelled: `and` stays `and`, `[]` stays `[]`, numbers keep their digits, redundant
parentheses stay. Before the result is handed out it is lexed again and checked to hold the
same tokens, the same map glyphs and the same comments in the same order, so a bug here
shows up as `FormatterBug` rather than as a changed mission.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, replace

from swarmspec.diagnostics import Diagnostic
from swarmspec.frontend import analyse
from swarmspec.frontend.resolve.grid import COMMENT_LIKE
from swarmspec.frontend.tokens import MAP_BLOCK, NEWLINE, Comment, Lexed, Token, lex
from swarmspec.source import SourceFile

INDENT = "  "
COMMENT_GAP = 2
"""Spaces between code and a comment after it (at least: comments in a paragraph align)."""

_OPENERS = frozenset({"(", "{"})
_CLOSERS = frozenset({")", "}", ","})
_GLUED_PREFIXES = frozenset({"!", "[]", "<>"})
"""Symbolic prefix operators written against their operand: `!battery`, `[]<>goal`."""
_BLOCKS = frozenset({"LEGEND", "SWARM", "CONTROL"})
_ALIGNED = frozenset({"FORMATION", "REGION", "DEFINE"})
"""Statements whose `=` lines up with that of the same statements around them."""
_CELL_STATEMENTS = frozenset({"REGION", "START"})
"""Statements whose `(a, b)` pairs are cells, written `(c,r)`."""


class FormatterBug(Exception):
    """The formatted text would not hold the same tokens and comments: a bug, never shown as
    a result."""


@dataclass(frozen=True)
class Formatted:
    """The outcome of formatting one source."""

    source: SourceFile
    text: str | None
    """The formatted text; None when the source does not parse (see `diagnostics`)."""
    diagnostics: tuple[Diagnostic, ...] = ()

    @property
    def changed(self) -> bool:
        return self.text is not None and self.text != self.source.text


@dataclass(frozen=True)
class _Line:
    """One output line before alignment: `head` is what precedes the aligned `=`."""

    depth: int
    code: str = ""
    comment: str | None = None
    kind: str = ""
    """The line's first terminal (`FORMATION`, `END`, ...); "" for comment and blank lines."""
    head: str | None = None
    group: str | None = None

    @property
    def blank(self) -> bool:
        return not self.code and self.comment is None


def format_source(source: SourceFile) -> Formatted:
    """Format `source`; a source the front end cannot parse comes back with its errors.

    Errors found after parsing (an unknown name, a bad value) do not stop formatting.
    """
    if source.text.startswith("\ufeff"):  # a byte-order mark is no part of the text
        source = SourceFile(source.name, source.text[1:])
    front = analyse(source)
    lexed = lex(source.text) if front.tree is not None else None
    if lexed is None:
        return Formatted(source, None, tuple(d for d in front.diagnostics if d.is_error))
    text = _render(_lines(lexed))
    _check_same(lexed, text)
    if "\r\n" in source.text.split("\n", 1)[0] + "\n":
        text = text.replace("\n", "\r\n")  # keep a file's Windows line ends
    return Formatted(source, text)


def format_text(text: str, name: str = "<input>") -> Formatted:
    return format_source(SourceFile(name, text))


# --- tokens -> lines ----------------------------------------------------------------------

def _physical_lines(lexed: Lexed) -> Iterator[tuple[list[Token], Comment | None, int]]:
    """(tokens, comment, blank lines after) for each line of the text, in order."""
    comments = {c.line: c for c in lexed.comments}
    current: list[Token] = []
    for token in lexed.tokens:
        if token.kind != NEWLINE:
            current.append(token)
            continue
        yield current, comments.get(token.line), token.text.count("\n") - 1
        current = []


def _lines(lexed: Lexed) -> list[_Line]:
    comments = {c.line: c for c in lexed.comments}
    out: list[_Line] = []
    depth = 0
    block = ""
    for tokens, comment, blanks in _physical_lines(lexed):
        text = comment.text if comment else None
        first = tokens[0].kind if tokens else ""
        if first == MAP_BLOCK:
            out += _map_lines(tokens[0], comments.get(tokens[0].line), text)
        elif first == "END":
            depth, block = 0, ""
            out.append(_Line(0, "end", text, "END"))
        elif not tokens:
            out.append(_Line(depth, "", text))
        else:
            out.append(_statement_line(tokens, depth, block, text))
        if first in _BLOCKS:
            depth, block = 1, first
        out += [_Line(depth)] * blanks
    return out


def _statement_line(tokens: list[Token], depth: int, block: str, comment: str | None) -> _Line:
    kind = tokens[0].kind
    code = _join(tokens, cells=kind in _CELL_STATEMENTS)
    equals = next((k for k, t in enumerate(tokens) if t.kind == "EQUAL"), None)
    group = "LEGEND" if block == "LEGEND" else kind if kind in _ALIGNED and depth == 0 else None
    if group is None or equals is None:
        return _Line(depth, code, comment, kind)
    head = _join(tokens[:equals], cells=False)
    return _Line(depth, code, comment, kind, head, group)


def _map_lines(token: Token, header: Comment | None, end_comment: str | None) -> list[_Line]:
    """`map`, one line per row of glyphs (blank rows dropped: they are no rows), `end`."""
    rows = token.text.split("\n")[1:-1]
    lines = [_Line(0, "map", header.text if header else None, MAP_BLOCK)]
    # A row ending in what looks like a comment stays as written: lint explains it (E301),
    # and spreading `# the wall` into glyphs would hide that.
    lines += [_Line(1, row.strip() if COMMENT_LIKE.search(row) else
                    " ".join("".join(row.split())), kind=MAP_BLOCK)
              for row in rows if row.strip()]
    lines.append(_Line(0, "end", end_comment, "END"))
    return lines


def _join(tokens: Sequence[Token], *, cells: bool) -> str:
    """The tokens of one line with the canonical spaces between them."""
    parts: list[str] = []
    depth = 0
    previous = ""
    for token in tokens:
        text = token.text
        glued = (previous in _OPENERS or previous in _GLUED_PREFIXES or text in _CLOSERS
                 or (cells and depth > 0 and previous == ","))
        if parts and not glued:
            parts.append(" ")
        parts.append(text)
        depth += (text == "(") - (text == ")")
        previous = text
    return "".join(parts)


# --- lines -> text ------------------------------------------------------------------------

def _render(lines: list[_Line]) -> str:
    lines = _aligned(_without_extra_blanks(lines))
    width = _comment_columns(lines)
    out = []
    for line, column in zip(lines, width, strict=True):
        code = INDENT * line.depth + line.code if line.code else ""
        if line.comment is None:
            out.append(code)
        elif not line.code:
            out.append(INDENT * line.depth + line.comment)
        else:
            out.append(code.ljust(column) + line.comment)
    return "\n".join(out) + "\n"


def _without_extra_blanks(lines: list[_Line]) -> list[_Line]:
    """At most one blank line in a row; none at the ends of the file or of a block."""
    out: list[_Line] = []
    for k, line in enumerate(lines):
        if line.blank:
            before = out[-1] if out else None
            after = next((n for n in lines[k + 1:] if not n.blank), None)
            if (before is None or after is None or before.blank or before.kind in _BLOCKS
                    or (after.kind == "END" and line.depth == 1)):
                continue
        out.append(line)
    return out


def _paragraphs(lines: list[_Line]) -> Iterator[list[int]]:
    """Indices of the runs of lines without a blank line between them."""
    run: list[int] = []
    for k, line in enumerate(lines):
        if not line.blank:
            run.append(k)
        elif run:
            yield run
            run = []
    if run:
        yield run


def _groups(lines: list[_Line]) -> Iterator[list[int]]:
    """Indices of the runs of consecutive statements of one aligned kind (comment lines
    between them do not break a run; anything else does)."""
    run: list[int] = []
    for k, line in enumerate(lines):
        if line.group is not None and run and lines[run[0]].group == line.group:
            run.append(k)
            continue
        if not line.code and line.comment is not None:
            continue
        if run:
            yield run
        run = [k] if line.group is not None else []
    if run:
        yield run


def _aligned(lines: list[_Line]) -> list[_Line]:
    """Pad the names before `=` so that the `=` of each group lines up."""
    out = list(lines)
    for run in _groups(lines):
        width = max(len(lines[k].head or "") for k in run)
        for k in run:
            line = lines[k]
            head = line.head or ""
            out[k] = replace(line, code=head.ljust(width) + line.code[len(head):])
    return out


def _comment_columns(lines: list[_Line]) -> list[int]:
    """The column (0-based) of the comment after the code of each line, per paragraph."""
    columns = [0] * len(lines)
    for run in _paragraphs(lines):
        with_comment = [k for k in run if lines[k].code and lines[k].comment is not None]
        column = max((len(INDENT * lines[k].depth + lines[k].code) for k in with_comment),
                     default=0) + COMMENT_GAP
        for k in with_comment:
            columns[k] = column
    return columns


# --- the check: same tokens, same glyphs, same comments -----------------------------------

def _essence(lexed: Lexed) -> tuple[list[tuple[str, str]], list[str]]:
    """What formatting must not change: the tokens (line ends merged, map blocks as their
    rows of glyphs) and the comments, in order."""
    words: list[tuple[str, str]] = []
    for token in lexed.tokens:
        if token.kind == NEWLINE:
            if words and words[-1][0] != NEWLINE:
                words.append((NEWLINE, ""))
        elif token.kind == MAP_BLOCK:
            rows = ["".join(row.split()) for row in token.text.split("\n")[1:-1]]
            words.append((MAP_BLOCK, "\n".join(row for row in rows if row)))
        else:
            words.append((token.kind, token.text))
    return words, [c.text for c in lexed.comments]


def _check_same(original: Lexed, text: str) -> None:
    again = lex(text)
    if again is None:
        raise FormatterBug("the formatted text does not parse")
    if _essence(again) != _essence(original):
        raise FormatterBug("the formatted text holds other tokens or comments than the source")
