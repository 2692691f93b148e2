"""Error recovery: what to blank out after a syntax error, and the limits checked around parsing.

The parser reports one error per Lark run; blanking the offending statement (or the
whole block) and parsing again lets one run report several. The checks here also
find what a parse would get wrong or choke on: blocks never closed, parentheses or
operators nested absurdly deep.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterator

from lark import Token, Tree

from swarmspec import formula as fm
from swarmspec.diagnostics import Diagnostic, Note, Span, error
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.parser.grammar import (
    BLOCK_KEYWORDS,
    END_KEYWORD,
    MAP_KEYWORD,
    STATEMENT_KEYWORDS,
)
from swarmspec.limits import MAX_ERRORS, MAX_NESTING, MAX_TOKENS


def _one_of(words: tuple[str, ...]) -> str:
    return "(" + "|".join(map(re.escape, words)) + ")"


BLOCK_HEADER = re.compile(rf"^[ \t]*{_one_of(BLOCK_KEYWORDS)}\b")
BLOCK_ALONE = re.compile(rf"^[ \t]*{_one_of(BLOCK_KEYWORDS)}[ \t]*(#.*)?$")
"""A block's first line: its keyword alone, perhaps with a comment."""
BLOCK_END = re.compile(rf"^[ \t]*{re.escape(END_KEYWORD)}\b")
MAP_HEADER = re.compile(rf"^[ \t]*{re.escape(MAP_KEYWORD)}[ \t]*(#.*)?$")

# `map` does not count here, as it never has: a `map` line inside an open block is
# left to the parser's own message rather than reported as the block not being closed.
_STATEMENT_LINE = re.compile(
    rf"^[ \t]*{_one_of(tuple(k for k in STATEMENT_KEYWORDS if k != MAP_KEYWORD))}\b")

_EXPRESSION_RULES = frozenset({
    "iff", "implies", "or_", "and_", "not_", "next", "always", "eventually",
    "region_union", "region_inter", "region_complement",
})


def unclosed_blocks(text: str, file: str) -> list[tuple[Diagnostic, int, int]]:
    """Blocks whose `end` is missing, so that the next statement would be read as an entry
    (or, for a map, as map rows, up to some later block's `end`).

    Returns each error with the (1-based, inclusive) lines to blank out.
    """
    found: list[tuple[Diagnostic, int, int]] = []
    lines = text.split("\n")
    k = 0
    while k < len(lines):
        header = BLOCK_ALONE.match(lines[k])
        if not header:
            k += 1
            continue
        start = k
        k += 1
        while k < len(lines) and not BLOCK_END.match(lines[k]):
            if _STATEMENT_LINE.match(lines[k]):
                found.append((_unclosed(header, start + 1, lines[k], k + 1, file), start + 1, k))
                break
            k += 1
    return found


def _unclosed(header: re.Match[str], line: int, statement_line: str, statement_at: int,
              file: str) -> Diagnostic:
    """E003 for the block opened by `header` on `line`, cut short by a statement."""
    kind = header.group(1)
    column = header.start(1) + 1
    statement = statement_line.lstrip().split()[0]
    return error("E003", f"the {kind} block is not closed",
                 Span(file, line, column, line, column + len(kind)),
                 notes=[Note(f"'{statement}' starts a statement, so the {kind} block should "
                             "have ended before it", Span.point(file, statement_at, 1))],
                 suggestion="end the block with a line holding only 'end'")


def blank_lines(text: str, first: int, last: int) -> str:
    """`text` with lines `first` to `last` (1-based, inclusive) replaced by blanks."""
    lines = text.split("\n")
    for k in range(first - 1, min(last, len(lines))):
        lines[k] = " " * len(lines[k])
    return "\n".join(lines)


def blank_statement(text: str, line: int) -> str:
    """Replace the statement on `line` with blanks (a whole block if it is a header)."""
    lines = text.split("\n")
    index = min(max(line - 1, 0), len(lines) - 1)
    last = index
    if BLOCK_HEADER.match(lines[index]):
        # A map that is never closed swallows the rest of the file: its rows are not
        # statements, and reporting each of them would bury the real error.
        unclosed = len(lines) - 1 if MAP_HEADER.match(lines[index]) else index
        last = next((k for k in range(index + 1, len(lines)) if BLOCK_END.match(lines[k])),
                    unclosed)
    return blank_lines(text, index + 1, last + 1)


def statement_lines(text: str) -> Iterator[tuple[int, str]]:
    """(1-based number, text) of every line outside a map block: a map's rows are glyphs, in
    which `#` is an obstacle, not a comment."""
    in_map = False
    for number, line in enumerate(text.split("\n"), start=1):
        if in_map:
            in_map = not BLOCK_END.match(line)
        elif MAP_HEADER.match(line):
            in_map = True
        else:
            yield number, line


def without_comment_lines(text: str) -> str:
    """`text` with each line that holds only a comment emptied (outside maps): the parser then
    skips a run of them as one line end. Line numbers do not change."""
    lines = text.split("\n")
    for number, line in statement_lines(text):
        if line.lstrip().startswith("#"):
            lines[number - 1] = ""
    return "\n".join(lines)


_WORD_OR_SYMBOL = re.compile(r"[A-Za-z0-9_.+-]+|\S")


def too_many_tokens(text: str, file: str) -> Diagnostic | None:
    """E011 if the text outside the map holds more than MAX_TOKENS words and symbols: the
    parser's time grows with them (some 20 microseconds each), and a hand-written mission
    has a few thousand."""
    count = 0
    for number, line in statement_lines(text):
        count += len(_WORD_OR_SYMBOL.findall(line.split("#", 1)[0]))
        if count > MAX_TOKENS:
            return error("E011", f"the mission holds more than {MAX_TOKENS:,} words and symbols "
                                 "outside its map (the limit)", Span.point(file, number, 1),
                         suggestion="a mission this long is generated: draw cells in the map "
                                    "(its rows do not count), or split it into missions")
    return None


_EXPRESSION = "expression (each operator counts as a level)"


def _nested_too_deep(what: str, span: Span) -> Diagnostic:
    """E005, the same from the scan before parsing and from the parse tree."""
    return error("E005", f"{what} nested more than {MAX_NESTING} levels deep", span,
                 suggestion="split the formula into `define` statements")


def paren_depth_errors(text: str, file: str) -> list[Diagnostic]:
    """Lines nested deeper than MAX_NESTING, found before parsing (E005): parentheses, runs of
    prefix operators, and chains of binary ones (`a & a & ...` nests one level per `&`).

    Parentheses do not show in the parse tree, so the tree's depth check does not see
    `((((p))))`; and a chain of a million operators would cost the parser seconds before the
    tree could be checked. This scan finds both in time linear in the text.
    """
    found: list[Diagnostic] = []
    for number, line in statement_lines(text):
        too_deep = _too_deep(line) if len(line) > MAX_NESTING else None  # else it cannot be
        if too_deep is not None:
            column, what = too_deep
            found.append(_nested_too_deep(what, Span.point(file, number, column)))
        if len(found) >= MAX_ERRORS:
            break
    return found


_IS_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SPELLINGS = [spelling for op in fm.OPERATORS for spelling in op.spellings]
_WORDS = sorted(s for s in _SPELLINGS if _IS_WORD.fullmatch(s))
_SYMBOLS = sorted((s for s in _SPELLINGS if not _IS_WORD.fullmatch(s)), key=len, reverse=True)
_SYMBOL_CHARS = re.escape("".join(sorted(set("".join(_SYMBOLS)))))
_TOKEN = re.compile("|".join([
    "#", r"\(", r"\)",
    *map(re.escape, _SYMBOLS),                   # longest first: `<->` before `->`
    r"\b(?:" + "|".join(_WORDS) + r")\b",       # `next`, not the start of `nextstep`
    rf"[^\s()#{_SYMBOL_CHARS}]+",                # any other word or number
    r"\S",
]))
"""The tokens the nesting scan tells apart, read off the operator table: a comment,
parentheses, every spelling of every operator; anything else is a word or a symbol."""
_LEVEL = {s: op.precedence for op in fm.OPERATORS if op.arity == 2 for s in op.spellings}
"""Binary operators by precedence: a chain of one level, with no looser operator between,
nests one level per operator."""
_TIGHTEST = max(_LEVEL.values())
_PREFIX = frozenset(s for op in fm.OPERATORS if op.fixity is fm.Fixity.PREFIX
                    for s in op.spellings)


def _too_deep(line: str) -> tuple[int, str] | None:
    """(1-based column, what) of the first place `line` nests deeper than MAX_NESTING."""
    groups = [[0] * (_TIGHTEST + 1)]  # per open parenthesis: chain length of each level
    prefix = 0
    for m in _TOKEN.finditer(line):
        token, column = m.group(), m.start() + 1
        if token == "#":
            break
        if token == "(":
            groups.append([0] * (_TIGHTEST + 1))
            if len(groups) - 1 > MAX_NESTING:
                return column, "parentheses"
        elif token == ")":
            if len(groups) > 1:
                groups.pop()
        elif token in _LEVEL:
            level, counts = _LEVEL[token], groups[-1]
            counts[level + 1:] = [0] * (_TIGHTEST - level)
            counts[level] += 1
            if counts[level] > MAX_NESTING:
                return column, _EXPRESSION
        prefix = prefix + 1 if token in _PREFIX else 0
        if prefix > MAX_NESTING:
            return column, _EXPRESSION
    return None


def nesting_errors(tree: Tree[Token], file: str) -> list[Diagnostic]:
    """Reject absurdly deep formulas before the (recursive) tree builder sees them.

    Each operator counts one level, so does a chain `a | b | c` (it is a nested tree).
    One error per statement at most.
    """
    found: dict[int, Diagnostic] = {}
    stack: list[tuple[Tree[Token] | Token, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, Tree):
            continue
        if node.data in _EXPRESSION_RULES:
            depth += 1
        if depth > MAX_NESTING:
            meta = node.meta
            if meta.line not in found:
                found[meta.line] = _nested_too_deep(
                    _EXPRESSION, Span(file, meta.line, meta.column, meta.line, meta.column + 1))
            continue
        stack.extend((child, depth) for child in node.children)
    return [found[line] for line in sorted(found)]


_DECLARING = frozenset({"region", "formation", "input", "define"})
_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_LEGEND_ENTRY = re.compile(r"^[ \t]*(\S)[ \t]*=[ \t]*([A-Za-z_][A-Za-z0-9_]*)?")


def _statement_keyword(word: str) -> str:
    """`word` if it is a statement keyword, else the keyword it misspells, else `word`."""
    if word in STATEMENT_KEYWORDS:
        return word
    close = difflib.get_close_matches(word, STATEMENT_KEYWORDS, n=1, cutoff=0.8)
    return close[0] if close else word


def _declared(keyword: str, words: list[str]) -> tuple[str, ...]:
    """The name a broken statement line seems to declare: `region r = ...`, `input i : ...`,
    or a misspelled statement of that shape (`formaton f = ...`)."""
    if len(words) < 2 or not _IDENTIFIER.match(words[1]):
        return ()
    if keyword in _DECLARING or (keyword not in STATEMENT_KEYWORDS and len(words) > 2
                                 and words[2][:1] in "=:"):
        return (words[1],)
    return ()


def broken_statements(text: str, work: str, file: str) -> list[sx.BrokenStmt]:
    """The statements blanked out of `text` to give `work`, and what each seems to declare.

    Every blanked line is one, except the lines right after a blanked block header (its
    entries, its rows) which belong to the block; a line inside a block that is not blanked
    is one whose keyword is the block key it sets (`robots`)."""
    found: list[sx.BrokenStmt] = []
    keyword: str | None = None
    names: list[str] = []
    first = last = 0

    def close() -> None:
        if keyword is not None:
            found.append(sx.BrokenStmt(keyword, tuple(dict.fromkeys(names)),
                                       Span(file, first, 1, last, len(lines[last - 1]) + 1)))

    lines = text.split("\n")
    for number, (before, after) in enumerate(zip(lines, work.split("\n"), strict=True), start=1):
        if before == after:
            if before.strip():  # a line kept: the broken statement, if any, ended before it
                close()
                keyword = None
            continue
        words = before.split()
        if not words:  # only whitespace Python sees as such (U+2028...): no statement
            continue
        entry = _LEGEND_ENTRY.match(before)
        glyph = [g for g in entry.groups() if g] if entry else []
        if keyword in BLOCK_KEYWORDS and words[0] not in STATEMENT_KEYWORDS:
            names.extend(glyph)  # a line of the broken block
            last = number
            continue
        close()
        keyword = _statement_keyword(words[0])
        names = [*_declared(keyword, words), *glyph]
        first = last = number
    close()
    return found
