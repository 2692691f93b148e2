"""The tokens of a .swarm text as the front end's own lexer reads them, and the comments it skips.

The formatter and the language server need what the syntax tree drops: the operators as
spelled, the line structure and the comments. The tokens come from the parser itself (Lark's
interactive parser steps through the very lexer and grammar `parse` uses), so there is no
second lexer to disagree with it. Comments are recovered from the source text: the lexer
ignores only spaces and comments, so whatever lies between two tokens is blank or one comment.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from lark import Token as LarkToken
from lark.exceptions import UnexpectedInput

from swarmspec.frontend.parser.grammar import GluedKeyword, lark_parser, parse_text

NEWLINE = "_NL"
"""The terminal that ends a statement (one or more line ends)."""

MAP_BLOCK = "MAP_BLOCK"
"""The terminal holding a whole `map ... end` block: its lines are glyphs, not tokens."""


@dataclass(frozen=True)
class Token:
    """One terminal: its grammar name (`NAME`, `NUMBER`, `ALWAYS`, `LPAR`...) and where it is."""

    kind: str
    text: str
    line: int
    column: int
    """1-based, in characters, as every `Span` counts."""
    start: int
    end: int
    """Offsets into `Lexed.text`, end exclusive."""


@dataclass(frozen=True)
class Comment:
    """`# ...` to the end of its line (trailing blanks dropped)."""

    text: str
    line: int
    column: int
    start: int


@dataclass(frozen=True)
class Lexed:
    """A text that parses, split into its tokens and comments."""

    text: str
    """The text as the parser reads it: line ends `\\n`, ending with one."""
    tokens: tuple[Token, ...]
    comments: tuple[Comment, ...]


def normalize(text: str) -> str:
    """The text as `parse` reads it: `\\r\\n` becomes `\\n`, and it ends with a line end."""
    text = text.replace("\r\n", "\n")
    return text if text.endswith("\n") else text + "\n"


def lex(text: str) -> Lexed | None:
    """The tokens and comments of `text`, or None when it does not parse (then `parse`
    says why)."""
    text = normalize(text)
    try:
        # A full parse first: it validates the text, and it is what points the parser's
        # keyword-boundary check (a post-lexer) at this text for the token walk below.
        parse_text(text)
        raw = list(lark_parser().parse_interactive(text).iter_parse())
    except (UnexpectedInput, GluedKeyword):
        return None
    tokens = tuple(map(_token, raw))
    return Lexed(text, tokens, _comments(text, tokens))


def _token(t: LarkToken) -> Token:
    return Token(t.type, str(t), t.line or 1, t.column or 1, t.start_pos or 0, t.end_pos or 0)


def _comments(text: str, tokens: tuple[Token, ...]) -> tuple[Comment, ...]:
    """The comments in the gaps between tokens, and the one on a map block's first line."""
    found: list[Comment] = []
    previous_end = 0
    for token in (*tokens, None):
        gap_end = token.start if token is not None else len(text)
        hash_at = text.find("#", previous_end, gap_end)
        if hash_at >= 0:
            found.append(_comment(text, hash_at, text[hash_at:gap_end]))
        if token is None:
            break
        if token.kind == MAP_BLOCK:
            header = token.text.split("\n", 1)[0]
            if "#" in header:
                found.append(_comment(text, token.start + header.index("#"),
                                      header[header.index("#"):]))
        previous_end = token.end
    return tuple(found)


def _comment(text: str, offset: int, body: str) -> Comment:
    line = text.count("\n", 0, offset) + 1
    column = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return Comment(body.rstrip(), line, column, offset)


KEYWORD_TEXT: dict[str, str] = {t.name: str(t.pattern.value) for t in lark_parser().terminals
                                if t.pattern.type == "str"}
"""Terminal name -> the text of each fixed terminal (`ALWAYS` -> always, `LPAR` -> `(`)."""


@dataclass(frozen=True)
class Expected:
    """What the parser makes of an unfinished text: its tokens, and the terminals it would
    accept next."""

    tokens: tuple[Token, ...]
    accepts: frozenset[str]


def expected(prefix: str) -> Expected | None:
    """The tokens of `prefix` (text up to a cursor) and what may follow them; None when the
    prefix is already wrong."""
    try:
        parse_text(prefix)  # points the keyword-boundary check at `prefix` (it may well fail)
    except (UnexpectedInput, GluedKeyword):
        pass
    interactive = lark_parser().parse_interactive(prefix)
    try:
        raw = list(interactive.iter_parse())
        accepted: Callable[[], set[str]] = interactive.accepts  # Lark leaves it unannotated
        accepts = frozenset(accepted())
    except (UnexpectedInput, GluedKeyword):
        return None
    return Expected(tuple(map(_token, raw)), accepts)
