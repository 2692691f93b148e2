"""Text -> syntax tree, with positioned, friendly syntax errors.

Parsing never raises on bad input: `parse` returns the tree (or None) and a
list of diagnostics. After a syntax error the offending line (or block) is
blanked out and the text parsed again, so one run reports several errors; the
tree of what is left (`recovered`, the blanked statements as `BrokenStmt`s) lets
the semantic checks of the rest of the file run too.

The stages: `grammar` (the Lark parser and the keywords), `recovery` (what to
blank out, and the limits checked around parsing), `messages` (Lark's
exceptions in words) and `builder` (the syntax tree).
"""

from __future__ import annotations

from dataclasses import dataclass

from lark.exceptions import UnexpectedInput

from swarmspec.diagnostics import Diagnostic
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.parser.builder import build
from swarmspec.frontend.parser.grammar import GluedKeyword, parse_text
from swarmspec.frontend.parser.messages import note_non_ascii, syntax_error
from swarmspec.frontend.parser.recovery import (
    blank_lines,
    blank_statement,
    broken_statements,
    nesting_errors,
    paren_depth_errors,
    too_many_tokens,
    unclosed_blocks,
    without_comment_lines,
)
from swarmspec.limits import MAX_ERRORS


@dataclass(frozen=True)
class ParseResult:
    tree: sx.File | None
    """The whole file's tree; None when there is any syntax error."""
    diagnostics: tuple[Diagnostic, ...]
    recovered: sx.File | None = None
    """After syntax errors, the tree of the rest of the file (each statement blanked out is a
    `BrokenStmt` in it), for the semantic checks; None if nothing could be recovered."""


def parse(text: str, file: str = "<input>") -> ParseResult:
    """Parse `text`; on syntax errors, recover line by line and report each."""
    text = text.replace("\r\n", "\n")
    if not text.endswith("\n"):
        text += "\n"
    too_long = too_many_tokens(text, file)
    if too_long is not None:
        return ParseResult(None, (too_long,))
    text = without_comment_lines(text)
    diagnostics: list[Diagnostic] = []
    work = text
    for diag, first, last in unclosed_blocks(text, file):
        diagnostics.append(diag)
        work = blank_lines(work, first, last)
    for diag in paren_depth_errors(work, file):
        diagnostics.append(diag)
        work = blank_statement(work, diag.span.line)
    while True:
        try:
            tree = parse_text(work)
        except (UnexpectedInput, GluedKeyword) as exc:
            diag = note_non_ascii(syntax_error(exc, work, file), work)
            if diag in diagnostics or len(diagnostics) >= MAX_ERRORS:
                break
            diagnostics.append(diag)
            blanked = blank_statement(work, diag.span.line)
            if blanked == work:
                break
            work = blanked
            continue
        too_deep = nesting_errors(tree, file)
        if too_deep:
            return ParseResult(None, (*diagnostics, *too_deep))
        built = build(tree, file)
        if not diagnostics:
            return ParseResult(built, ())
        statements = sorted((*built.statements, *broken_statements(text, work, file)),
                            key=lambda s: (s.span.line, s.span.column))
        return ParseResult(None, tuple(diagnostics), sx.File(tuple(statements), built.span))
    return ParseResult(None, tuple(diagnostics))
