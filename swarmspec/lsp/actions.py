"""Edits the server proposes: the fixes diagnostics already suggest, and formatting.

A diagnostic whose help says "did you mean 'goal'?" gets a quick fix writing `goal` over the
misspelt word. The wording is not copied here: it is read off the resolver's own
`did_you_mean`, so the two cannot drift apart. Formatting is `swarmspec fmt`, sent as the
changed lines only (the cursor and the editor's marks stay where nothing changed).
"""

from __future__ import annotations

import difflib
import re

from lsprotocol import types

from swarmspec.diagnostics import Diagnostic, Span
from swarmspec.frontend.formatter import format_text
from swarmspec.frontend.resolve import did_you_mean
from swarmspec.lsp.analysis import Analysis
from swarmspec.lsp.convert import Positions, diagnostic
from swarmspec.lsp.navigation import IDENTIFIER


def _did_you_mean_pattern() -> re.Pattern[str]:
    marker = "zzmarkerzz"
    text = did_you_mean(marker, [marker])
    assert text is not None and marker in text
    before, after = text.split(marker)
    return re.compile(re.escape(before) + f"({IDENTIFIER.pattern})" + re.escape(after))


DID_YOU_MEAN = _did_you_mean_pattern()


def replacement(d: Diagnostic, analysis: Analysis) -> str | None:
    """The name a diagnostic's help suggests writing over its span, if it suggests one and
    its span is one word."""
    match = DID_YOU_MEAN.fullmatch(d.suggestion or "")
    s = d.span
    if match is None or s.line != s.end_line:
        return None
    written = (analysis.source.line(s.line) or "")[s.column - 1:s.end_column - 1]
    if IDENTIFIER.fullmatch(written) is None or written == match.group(1):
        return None
    return match.group(1)


def _overlaps(span: Span, start: tuple[int, int], end: tuple[int, int]) -> bool:
    return (span.line, span.column) <= end and start <= (span.end_line, span.end_column)


def quick_fixes(analysis: Analysis, start: tuple[int, int], end: tuple[int, int],
                at: Positions) -> list[types.CodeAction]:
    """A quick fix for each suggested name among the diagnostics in the range (1-based)."""
    actions = []
    for d in analysis.diagnostics:
        new = replacement(d, analysis)
        if new is None or not _overlaps(d.span, start, end):
            continue
        edit = types.WorkspaceEdit(changes={at.uri: [types.TextEdit(at.range(d.span), new)]})
        actions.append(types.CodeAction(
            title=f"Change to '{new}'", kind=types.CodeActionKind.QuickFix,
            diagnostics=[diagnostic(d, at)], edit=edit, is_preferred=True))
    return actions


def _lines(text: str) -> list[str]:
    """The lines of `text`, each with its line end (the last one perhaps without)."""
    parts = text.split("\n")
    return [p + "\n" for p in parts[:-1]] + ([parts[-1]] if parts[-1] else [])


def formatting(analysis: Analysis, at: Positions) -> list[types.TextEdit] | None:
    """`swarmspec fmt` of the document as edits; None when it does not parse."""
    result = format_text(analysis.source.text, analysis.source.name)
    if result.text is None:
        return None
    old, new = _lines(analysis.source.text), _lines(result.text)

    def start_of(line: int) -> types.Position:  # 0-based line; the end of the text past it
        if line < len(old) or old[-1].endswith("\n"):
            return at.position(line + 1, 1)
        return at.position(len(old), len(old[-1]) + 1)

    matcher = difflib.SequenceMatcher(None, old, new, autojunk=False)
    return [types.TextEdit(types.Range(start_of(i1), start_of(i2)), "".join(new[j1:j2]))
            for tag, i1, i2, j1, j2 in matcher.get_opcodes() if tag != "equal"]
