"""Text edits of the language server applied as an editor applies them."""

from __future__ import annotations

from collections.abc import Sequence

from lsprotocol import types


def apply(text: str, edits: Sequence[types.TextEdit]) -> str:
    """`text` with the edits made, the last first (positions count UTF-16 units, which for
    the ASCII texts of the tests are characters)."""
    lines = text.split("\n")
    starts = [0]
    for line in lines:
        starts.append(starts[-1] + len(line) + 1)

    def offset(p: types.Position) -> int:
        return min(starts[min(p.line, len(lines))] + p.character, len(text))

    for edit in sorted(edits, key=lambda e: (e.range.start.line, e.range.start.character),
                       reverse=True):
        text = text[:offset(edit.range.start)] + edit.new_text + text[offset(edit.range.end):]
    return text
