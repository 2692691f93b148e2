"""Lark's exceptions -> friendly syntax errors: what was expected, in words, and how to fix it.

Most messages come from the label table: example inputs that stop in a given LALR
state name what that state expects. The rest look at the token found and the
line around it (an unclosed parenthesis, `=` for `==`, a glued keyword...).
"""

from __future__ import annotations

import difflib
import functools
import re
import unicodedata
from dataclasses import replace

from lark import Token
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from swarmspec.diagnostics import Diagnostic, Note, Span, error
from swarmspec.frontend.parser.grammar import (
    MAP_KEYWORD,
    STATEMENT_KEYWORDS,
    GluedKeyword,
    lark_parser,
    parse_text,
)
from swarmspec.frontend.parser.recovery import BLOCK_ALONE, MAP_HEADER

# Terminals that are not one fixed string; a string terminal is shown as written ('true').
_FRIENDLY = {
    "NAME": "a name",
    "NUMBER": "a number",
    "GLYPH": "a glyph",
    "_NL": "the end of the line",
    "$END": "the end of the file",
    "MAP_BLOCK": "a map",
}

_STATEMENT_HELP = "a statement starts with one of: " + ", ".join(STATEMENT_KEYWORDS)
_FORMULA_HELP = ("a formula is built from names, 'true', 'false', 'input == value', "
                 "'!', '&', '|', '->', '<->', 'next', 'always', 'eventually' and parentheses")
_REGION_HELP = ("a region is 'cells (c,r) ...', 'rect (c1,r1) .. (c2,r2)', a region name, "
                "or regions combined with '|', '&', '!' and parentheses")
_WORKSPACE_HELP = "write 'workspace COLUMNS x ROWS cell SIZE', e.g. 'workspace 5 x 5 cell 1.0'"
_START_HELP = "write e.g. 'start home vertical' or 'start (0,0) vertical'"
_ONLY_HELP = "write e.g. 'only horizon, vertical in corridor'"
_FORMATION_HELP = ("give one offset per robot, relative to the centroid, e.g. "
                   "'formation line = (-0.35, 0) (0, 0) (0.35, 0)'")
_INPUT_HELP = "write e.g. 'input battery : bool = true' or 'input mode : {idle, search} = idle'"
_CELL_HELP = "a cell is written (COLUMN, ROW), e.g. (0, 0) for the lower-left cell"

# (what was expected, help, examples that stop in the same parser state).
# Each example is parsed once; an error in the same LALR state gets the label.
LABELS: tuple[tuple[str, str | None, tuple[str, ...]], ...] = (
    ("the mission's name", "write e.g. 'mission warehouse'", ("mission\n",)),
    ("the number of columns", _WORKSPACE_HELP, ("workspace\n",)),
    ("'x' between the columns and the rows", _WORKSPACE_HELP, ("workspace 5\n",)),
    ("the number of rows", _WORKSPACE_HELP, ("workspace 5 x\n",)),
    ("'cell' and the cell size", _WORKSPACE_HELP, ("workspace 5 x 5\n",)),
    ("the cell size in metres", _WORKSPACE_HELP, ("workspace 5 x 5 cell\n",)),
    ("where the swarm starts: a region name or a cell (c, r)", _START_HELP, ("start\n",)),
    ("a formation name", _START_HELP, ("start home\n", "start (0,0)\n")),
    ("a formation name", _ONLY_HELP, ("only\n", "only a,\n")),
    ("',' and another formation, or 'in' and a region", _ONLY_HELP, ("only a\n", "only a, b\n")),
    ("a region name", _ONLY_HELP, ("only a in\n", "only a, b in\n")),
    ("the formation's name", _FORMATION_HELP, ("formation\n",)),
    ("'=' and the offsets", _FORMATION_HELP, ("formation f\n",)),
    ("an offset (x, y)", _FORMATION_HELP, ("formation f =\n",)),
    ("another offset (x, y) or the end of the line", _FORMATION_HELP,
     ("formation f = (0,0) =\n",)),
    ("the x offset (a number)", _FORMATION_HELP, ("formation f = (\n",)),
    ("',' and the y offset", _FORMATION_HELP, ("formation f = (0\n",)),
    ("the y offset (a number)", _FORMATION_HELP, ("formation f = (0,\n",)),
    ("the region's name", _REGION_HELP, ("region\n",)),
    ("'=' and the region's cells", _REGION_HELP, ("region r\n",)),
    ("a region", _REGION_HELP, ("region r =\n", "region r = a |\n", "region r = a &\n",
                                 "region r = !\n", "region r = not\n", "region r = (\n")),
    ("a cell (c, r)", _CELL_HELP, ("region r = cells\n",)),
    ("another cell (c, r), an operator or the end of the line", _REGION_HELP,
     ("region r = cells (0,0) =\n",)),
    ("a corner cell (c, r)", "write 'rect (c1,r1) .. (c2,r2)'", ("region r = rect\n",)),
    ("'..' and the opposite corner", "write 'rect (c1,r1) .. (c2,r2)'",
     ("region r = rect (0,0)\n",)),
    ("the opposite corner (c, r)", "write 'rect (c1,r1) .. (c2,r2)'",
     ("region r = rect (0,0) ..\n",)),
    ("a column number", _CELL_HELP, ("start (\n", "region r = cells (\n")),
    ("',' and the row number", _CELL_HELP, ("start (0\n", "region r = cells (0\n")),
    ("the row number", _CELL_HELP, ("start (0,\n", "region r = cells (0,\n")),
    ("the input's name", _INPUT_HELP, ("input\n",)),
    ("':' and the input's type", _INPUT_HELP, ("input i\n",)),
    ("the input's type: 'bool' or a set of values {a, b, ...}", _INPUT_HELP, ("input i :\n",)),
    ("a value name", _INPUT_HELP, ("input i : {\n", "input i : {a,\n")),
    ("',' and another value, or '}'", _INPUT_HELP, ("input i : {a\n",)),
    ("the initial value", _INPUT_HELP, ("input i : bool =\n", "input i : {a} =\n")),
    ("'= VALUE' (the initial value) or the end of the line", _INPUT_HELP,
     ("input i : bool )\n", "input i : {a} )\n")),
    ("the define's name", "write e.g. 'define loaded = cargo & !alarm'", ("define\n",)),
    ("'=' and a formula", "write e.g. 'define loaded = cargo & !alarm'", ("define d\n",)),
    ("a formula", _FORMULA_HELP, (
        "define d =\n", "assume\n", "guarantee\n", "guarantee a &\n", "guarantee a |\n",
        "guarantee a ->\n", "guarantee a <->\n", "guarantee !\n", "guarantee always\n",
        "guarantee eventually\n", "guarantee next\n", "guarantee (\n", "guarantee a and\n",
        "guarantee a or\n", "guarantee not\n", "guarantee X\n", "guarantee G\n",
        "guarantee F\n", "guarantee []\n", "guarantee <>\n")),
    ("a value of the input", "compare an enumerated input with one of its values, "
                             "e.g. 'mode == search'", ("guarantee a ==\n", "guarantee a !=\n")),
    ("an operator or the end of the formula", _FORMULA_HELP, ("guarantee a b\n",)),
    ("a legend entry 'GLYPH = REGION' or 'end'", "write e.g. 'H = home'", ("legend\n=\n",)),
    ("'=' and the region's name", "write e.g. 'H = home'", ("legend\nH\n",)),
    ("the region's name", "write e.g. 'H = home'", ("legend\nH =\n",)),
    ("a value", "write 'KEY VALUE', e.g. 'robots 3'", ("swarm\nrobots\n", "control\nmu\n")),
    ("the end of the line: the block's entries go on the following lines",
     "write the block's name alone on its line, then one 'KEY VALUE' per line, then 'end'",
     ("swarm 3\n", "control 3\n", "legend 3\n")),
)


@functools.cache
def _label_table() -> dict[object, tuple[str, str | None]]:
    """LALR state -> (expected, help), from the examples above (parsed once)."""
    table: dict[object, tuple[str, str | None]] = {}
    for expected, help_text, examples in LABELS:
        for example in examples:
            try:
                parse_text(example)
            except UnexpectedToken as exc:
                table.setdefault(exc.state.position, (expected, help_text))
    return table


def _label(exc: UnexpectedToken) -> tuple[str, str | None] | None:
    if exc.state is None:
        return None
    return _label_table().get(exc.state.position)


def _describe_terminal(name: str) -> str:
    if name in _FRIENDLY:
        return _FRIENDLY[name]
    try:
        pattern = lark_parser().get_terminal(name).pattern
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


def _glued_keyword(exc: GluedKeyword, text: str, file: str) -> Diagnostic:
    token, word = exc.token, exc.word
    line, column = token.line or 1, token.column or 1
    span = Span(file, line, column, line, column + len(word))
    keyword = str(token)
    if not _line_text(text, line)[:column - 1].strip():
        return _unknown_statement(word, span)
    return error("E001", f"unexpected '{word}'", span,
                 suggestion=f"if you mean the keyword '{keyword}', put a space after it: "
                            f"'{keyword} {word[len(keyword):]}'")


def syntax_error(exc: UnexpectedInput | GluedKeyword, text: str, file: str) -> Diagnostic:
    if isinstance(exc, GluedKeyword):
        return _glued_keyword(exc, text, file)
    if isinstance(exc, UnexpectedToken):
        return _unexpected_token(exc, text, file)
    if isinstance(exc, UnexpectedCharacters):
        line, column = exc.line, exc.column
        pos = exc.pos_in_stream
        char = text[pos] if pos is not None and pos < len(text) else ""
        span = Span(file, line, column, line, column + 1)
        if MAP_HEADER.match(_line_text(text, line)):
            return error("E003", "the map block is not closed", span,
                         suggestion="end the map with a line holding only 'end'")
        shown = repr(char) if char.isprintable() and char not in "'\"" else \
            f"U+{ord(char):04X}" if char else "character"
        hint = None
        if char == "=" and exc.allowed and "EQUAL" not in exc.allowed:
            hint = "to compare an input with a value write '=='"
        elif exc.allowed:
            hint = f"expected {_expected_text(set(exc.allowed))}"
        return error("E001", f"unexpected character {shown}", span, suggestion=hint)
    if isinstance(exc, UnexpectedEOF):
        line = text.count("\n") or 1
        return error("E001", "unexpected end of file", Span.point(file, line, 1),
                     suggestion=f"expected {_expected_text(set(exc.expected))}")
    return error("E001", "syntax error", Span.point(file, exc.line, exc.column))


def note_non_ascii(diag: Diagnostic, text: str) -> Diagnostic:
    """Point out a non-ASCII look-alike (a Cyrillic 'о' for an 'o', say) in the marked word."""
    line = _line_text(text, diag.span.line)
    start = diag.span.column - 1
    word = re.match(r"\S*", line[start:])
    for offset, char in enumerate(word.group(0) if word else ""):
        if not char.isascii() and unicodedata.decimal(char, None) is not None:
            digits = "".join(str(unicodedata.decimal(c, "")) if not c.isascii() else c
                             for c in word.group(0)) if word else ""
            note = Note(f"column {start + offset + 1} holds U+{ord(char):04X} "
                        f"({unicodedata.name(char, 'a digit')}): numbers are written with the "
                        "ASCII digits 0-9")
            return replace(diag, notes=(*diag.notes, note),
                           suggestion=f"write '{digits}'" if digits.isascii() else
                           diag.suggestion)
        if not char.isascii():
            name = unicodedata.name(char, "an unnamed character")
            note = Note(f"column {start + offset + 1} holds U+{ord(char):04X} ({name}): names "
                        "and keywords are ASCII (A-Z, a-z, 0-9, _), so this may be a "
                        "look-alike of an ASCII letter")
            return replace(diag, notes=(*diag.notes, note))
    return diag


def _line_text(text: str, line: int) -> str:
    lines = text.split("\n")
    return lines[line - 1] if 0 < line <= len(lines) else ""


def _code_part(line: str) -> str:
    """The line without its comment."""
    cut = line.find("#")
    return line if cut < 0 else line[:cut]


def _open_parens(line: str, end_column: int) -> list[int]:
    """1-based columns of the '(' still open before `end_column`."""
    stack: list[int] = []
    for column, ch in enumerate(_code_part(line)[:end_column - 1], start=1):
        if ch == "(":
            stack.append(column)
        elif ch == ")" and stack:
            stack.pop()
    return stack


def _unknown_statement(word: str, span: Span) -> Diagnostic:
    close = difflib.get_close_matches(word, STATEMENT_KEYWORDS, n=1, cutoff=0.6)
    return error("E007", f"unknown statement '{word}'", span,
                 suggestion=f"did you mean '{close[0]}'?" if close else _STATEMENT_HELP)


def _unexpected_end(expected: set[str], text: str, file: str) -> Diagnostic:
    """The file ends inside a statement or, if `end` was expected, inside a block."""
    line = max(text.rstrip("\n").count("\n") + 1, 1)
    span = Span.point(file, line, len(_line_text(text, line)) + 1)
    if "END" not in expected:
        return error("E001", "unexpected end of file", span,
                     suggestion=f"expected {_expected_text(expected)}")
    headers = [(k, m) for k, row in enumerate(text.split("\n"), start=1)
               if (m := BLOCK_ALONE.match(row))]
    notes = []
    kind = "block"
    if headers:
        k, m = headers[-1]
        kind = f"{m.group(1)} block"
        notes = [Note(f"the {kind} starts here", Span(file, k, m.start(1) + 1, k, m.end(1) + 1))]
    return error("E003", f"the {kind} is not closed before the end of the file", span,
                 notes=notes,
                 suggestion="add a line holding only 'end' after the block's last entry")


def _unexpected_token(exc: UnexpectedToken, text: str, file: str) -> Diagnostic:
    token = exc.token
    expected = set(exc.accepts or exc.expected)
    if token.type == "$END":
        return _unexpected_end(expected, text, file)
    line = token.line or 1
    column = token.column or 1
    line_text = _line_text(text, line)
    end_column = column + max(len(str(token.value).split("\n")[0]), 1)
    span = Span(file, line, column, line, end_column)
    at_end = token.type == "_NL"
    if at_end:
        span = Span.point(file, line, len(line_text) + 1)
    if str(token.value) == MAP_KEYWORD and MAP_HEADER.match(line_text):
        return error("E003", "the map block is not closed before the end of the file",
                     Span(file, line, column, line, column + len(MAP_KEYWORD)),
                     suggestion="end the map with a line holding only 'end'")
    if token.type == "MAP_BLOCK" or str(token.value) == MAP_KEYWORD:
        return error("E001", "a map block is only allowed at the start of a line", span)
    if "MAP_BLOCK" in expected and not at_end:
        # A statement was expected here.
        if token.type == "NAME":
            return _unknown_statement(str(token.value), span)
        return error("E007", f"expected a statement, found {_found_text(token)}", span,
                     suggestion=_STATEMENT_HELP)
    opened = _open_parens(line_text, column)
    if "RPAR" in expected and opened and at_end:
        where = Span.point(file, line, opened[-1])
        return error("E008", "unclosed parenthesis: the line ends before the matching ')'", span,
                     notes=[Note("this '(' is never closed", where)],
                     suggestion="add the missing ')'")
    if token.type == "RPAR" and not opened:
        return error("E001", "unexpected ')': there is no '(' to close", span)
    hint = _known_mistake(token, expected, text)
    label = _label(exc)
    if label is not None:
        what, help_text = label
        if at_end:
            return error("E004", f"expected {what}", span, suggestion=hint or help_text)
        return error("E001", f"expected {what}, found {_found_text(token)}", span,
                     suggestion=hint or help_text)
    if at_end:
        return error("E004", "statement ends too early", span,
                     suggestion=f"expected {_expected_text(expected)}")
    return error("E001", f"unexpected {_found_text(token)}", span,
                 suggestion=hint or f"expected {_expected_text(expected)}")


def _known_mistake(token: Token, expected: set[str], text: str) -> str | None:
    """Help for a mistake often made (`=` for `==`, `&&`, two statements on one line)."""
    value = str(token.value)
    pos = token.start_pos if token.start_pos is not None else -1
    doubled = value in {"&", "|"} and pos > 0 and text[pos - 1] == value
    if value == "=" and ("EQ" in expected or "NE" in expected or "AMPERSAND" in expected):
        return "to compare an input with a value write '=='"
    if value in {"&&", "||"} or doubled:
        op = value[0]
        return f"write a single '{op}' (or '{'and' if op == '&' else 'or'}')"
    if expected == {"_NL"} and value in STATEMENT_KEYWORDS:
        return "one statement per line: start a new line before this"
    return None
