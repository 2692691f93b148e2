"""Between swarmspec's values and the protocol's: spans and positions, diagnostics.

A `Span` counts 1-based lines and columns in characters; the protocol counts 0-based lines
and columns in the code units the client and server agreed on (UTF-16 unless the client
offers another), so every conversion goes through the negotiated codec and the document's
own lines (split as the parser splits them: at `\\n` only).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from lsprotocol import types
from pygls.workspace.position_codec import PositionCodec, ServerTextPosition

from swarmspec.diagnostics import Diagnostic, Severity, Span

SOURCE = "swarmspec"

SEVERITY = {
    Severity.ERROR: types.DiagnosticSeverity.Error,
    Severity.WARNING: types.DiagnosticSeverity.Warning,
    Severity.INFO: types.DiagnosticSeverity.Information,
}

UNNECESSARY = frozenset({"W701", "W704"})
"""Codes that mark something never used: editors draw it faded."""


@dataclass(frozen=True)
class Positions:
    """One document's lines and the position codec agreed with the client."""

    uri: str
    lines: Sequence[str]
    codec: PositionCodec

    def position(self, line: int, column: int) -> types.Position:
        """A 1-based line and character column as a protocol position."""
        row, character = max(line - 1, 0), max(column - 1, 0)
        if row < len(self.lines) and self.lines[row].isascii():
            # one code unit per character in every encoding: the codec would count them one
            # by one, in Python, and a 4,000-value input line made rename take minutes
            return types.Position(row, min(character, len(self.lines[row])))
        return self.codec.position_to_client_units(self.lines,
                                                   ServerTextPosition(row, character))

    def range(self, span: Span) -> types.Range:
        return types.Range(self.position(span.line, span.column),
                           self.position(span.end_line, span.end_column))

    def location(self, span: Span) -> types.Location:
        return types.Location(self.uri, self.range(span))

    def point(self, position: types.Position) -> tuple[int, int]:
        """A protocol position as a 1-based line and character column, clamped into the
        document: past the end of a line is its end, past the last line the document's end."""
        if not self.lines:
            return 1, 1
        if position.line >= len(self.lines):
            return len(self.lines), len(self.lines[-1]) + 1
        text = self.lines[position.line]
        if text.isascii():
            return position.line + 1, min(position.character, len(text)) + 1
        # a copy, clamped: the codec would move a character past the end to before the last
        units = min(position.character, self.codec.client_num_units(text))
        server = self.codec.position_from_client_units(
            self.lines, types.Position(position.line, units))
        return server.line + 1, server.character + 1


def diagnostic(d: Diagnostic, at: Positions) -> types.Diagnostic:
    """A diagnostic as the protocol has it: the suggestion after the message (as `lint`
    prints it, `help: ...`), notes with a place as related information."""
    lines = [d.message]
    lines += [f"note: {n.message}" for n in d.notes if n.span is None]
    if d.suggestion:
        lines.append(f"help: {d.suggestion}")
    related = [types.DiagnosticRelatedInformation(at.location(n.span), n.message)
               for n in d.notes if n.span is not None]
    return types.Diagnostic(
        range=at.range(d.span), message="\n".join(lines), severity=SEVERITY[d.severity],
        code=d.code, source=SOURCE, related_information=related or None,
        tags=[types.DiagnosticTag.Unnecessary] if d.code in UNNECESSARY else None,
        data={"suggestion": d.suggestion} if d.suggestion else None)
