"""Completion: the keywords the grammar accepts at the cursor, and the names that fit there.

Which keywords may come next is the parser's answer, not a table of ours: the line up to the
cursor (after its block's header, inside a block) is fed to the front end's own LALR parser,
which says which terminals it accepts (`frontend.tokens.expected`). Where it accepts a name,
the statement tells which kind: `start` wants a region then a formation, `only` formations
then a region after `in`, a formula any atom (or, after `==`, a value of that input), a
`swarm` / `control` line one of that block's parameters.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Sequence

from lsprotocol import types

from swarmspec.controller.params import param_specs
from swarmspec.frontend.parser.grammar import (
    BLOCK_KEYWORDS,
    END_KEYWORD,
    MAP_KEYWORD,
    STATEMENT_KEYWORDS,
)
from swarmspec.frontend.tokens import KEYWORD_TEXT, MAP_BLOCK, NEWLINE, Token, expected
from swarmspec.lsp.analysis import Analysis, analyse
from swarmspec.lsp.index import Index
from swarmspec.mission import OBSTACLE

KINDS = {
    "keyword": types.CompletionItemKind.Keyword,
    "region": types.CompletionItemKind.Struct,
    "formation": types.CompletionItemKind.Class,
    "input": types.CompletionItemKind.Variable,
    "define": types.CompletionItemKind.Function,
    "value": types.CompletionItemKind.EnumMember,
    "param": types.CompletionItemKind.Property,
}

_WORD_END = re.compile(r"[A-Za-z_][A-Za-z0-9_]*$")
_FORMULA_STATEMENTS = frozenset({"ASSUME", "GUARANTEE", "DEFINE"})


def enclosing_block(lines: Sequence[str], line: int) -> str | None:
    """The block (`legend`, `swarm`, `control`, `map`) line `line` (1-based) is inside."""
    for k in range(line - 2, -1, -1):
        words = lines[k].split("#", 1)[0].split()  # a map row of `#` is no statement either
        if not words:
            continue
        if words[0] == END_KEYWORD:
            return None
        if words[0] in BLOCK_KEYWORDS and len(words) == 1:
            return words[0]
        if words[0] in STATEMENT_KEYWORDS:
            return None
    return None


def complete(index: Index | None, lines: Sequence[str], line: int,
             column: int) -> list[types.CompletionItem]:
    """What may be written at a 1-based position; `index` names what is declared."""
    text = lines[line - 1] if line <= len(lines) else ""
    before = text[:column - 1]
    block = enclosing_block(lines, line)
    if block == MAP_KEYWORD or "#" in before:
        return []  # map glyphs, or a comment
    stem = before[:len(before) - len(m.group())] if (m := _WORD_END.search(before)) else before
    found = expected((f"{block}\n" if block else "") + stem)
    if found is None:
        return []
    statement = list(found.tokens)
    while NEWLINE in (t.kind for t in statement):
        statement = statement[[t.kind for t in statement].index(NEWLINE) + 1:]
    items = [_item(word, "keyword") for word in sorted(_keywords(found.accepts))]
    if "NAME" in found.accepts:
        items += [_item(name, kind) for name, kind in _names(index, block, statement)]
    return items


def names_index(analysis: Analysis, line: int) -> Index | None:
    """The names declared in the document: its own index, or, while lines being typed keep
    it from parsing, the index of the document without them (the cursor's line and those
    the parser reports errors on)."""
    if analysis.index is not None:
        return analysis.index
    lines = analysis.source.text.split("\n")
    skipped = {line} | {n for d in analysis.diagnostics if d.is_error
                        for n in range(d.span.line, d.span.end_line + 1)}
    text = "\n".join("" if n in skipped else t for n, t in enumerate(lines, 1))
    return analyse(analysis.uri, analysis.source.name, text, None).index


def _keywords(accepts: Iterable[str]) -> set[str]:
    words = {KEYWORD_TEXT.get(t, "") for t in accepts} | (
        {MAP_KEYWORD} if MAP_BLOCK in accepts else set())
    return {w for w in words if w.isidentifier()}


def _names(index: Index | None, block: str | None,
           statement: list[Token]) -> list[tuple[str, str]]:
    """(name, kind) of the names a NAME may be here."""
    if block in ("swarm", "control"):
        if not statement:
            return [(key, "param") for key in param_specs(block)]
        spec = param_specs(block).get(statement[0].text)
        return [(choice, "value") for choice in spec.choices] if spec else []
    if index is None or block is not None or not statement:
        return []
    kinds = [t.kind for t in statement]
    first = kinds[0]
    if first == "START":
        wanted: tuple[str, ...] = ("region",) if len(kinds) == 1 else ("formation",)
    elif first == "ONLY":
        wanted = ("region",) if "IN" in kinds else ("formation",)
    elif first == "REGION" and "EQUAL" in kinds:
        wanted = ("region",)
    elif first == "INPUT" and "EQUAL" in kinds:
        domain = [t.text for t in statement[kinds.index("LBRACE"):] if t.kind == "NAME"] \
            if "LBRACE" in kinds else []
        return [(value, "value") for value in domain]
    elif first in _FORMULA_STATEMENTS and (first != "DEFINE" or "EQUAL" in kinds):
        if kinds[-1] in ("EQ", "NE") and len(statement) >= 2:
            return [(v, "value") for v in index.values(statement[-2].text)]
        wanted = ("region", "formation", "input", "define")
    else:
        return []
    names = [(n, index.declared[n].kind) for n in index.names(*wanted)]
    return names + ([(OBSTACLE, "region")] if "region" in wanted else [])


def _item(label: str, kind: str) -> types.CompletionItem:
    return types.CompletionItem(label=label, kind=KINDS[kind], detail=kind,
                                sort_text=f"{0 if kind != 'keyword' else 1}{label}")
