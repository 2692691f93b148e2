"""Go to definition, find references and rename, for regions, formations, inputs, defines
and the values of enumerated inputs."""

from __future__ import annotations

import re

from lsprotocol import types
from pygls.exceptions import JsonRpcInvalidParams

from swarmspec.frontend.resolve import RESERVED
from swarmspec.lsp.analysis import Analysis
from swarmspec.lsp.convert import Positions
from swarmspec.lsp.index import NAMED_KINDS, Occurrence
from swarmspec.mission import OBSTACLE

IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
"""A name, as the language's lexer reads one."""

RENAMABLE = (*NAMED_KINDS, "value")


def _symbol(analysis: Analysis, line: int, column: int) -> Occurrence | None:
    if analysis.index is None:
        return None
    found = analysis.index.at(line, column)
    return found if found is not None and found.kind in RENAMABLE else None


def definition(analysis: Analysis, line: int, column: int,
               at: Positions) -> types.Location | None:
    found = _symbol(analysis, line, column)
    if found is None or analysis.index is None:
        return None
    target = analysis.index.definition(found)
    return at.location(target.span) if target is not None else None


def references(analysis: Analysis, line: int, column: int, at: Positions,
               include_declaration: bool) -> list[types.Location]:
    found = _symbol(analysis, line, column)
    if found is None or analysis.index is None:
        return []
    return [at.location(o.span) for o in analysis.index.references(
        found, declarations=include_declaration)]


def prepare_rename(analysis: Analysis, line: int, column: int,
                   at: Positions) -> types.PrepareRenamePlaceholder | None:
    found = _symbol(analysis, line, column)
    if found is None or analysis.index is None or analysis.index.definition(found) is None:
        return None  # the built-in `obstacle`, or a name declared nowhere
    return types.PrepareRenamePlaceholder(at.range(found.span), found.name)


def rename(analysis: Analysis, line: int, column: int, new_name: str,
           at: Positions) -> types.WorkspaceEdit | None:
    """Every occurrence renamed; refused (an error the editor shows) when the new name is
    not a name, a reserved word, or already taken."""
    found = _symbol(analysis, line, column)
    index = analysis.index
    if found is None or index is None or index.definition(found) is None:
        return None
    problem = name_problem(analysis, found, new_name)
    if problem is not None:
        raise JsonRpcInvalidParams(problem)
    edits = [types.TextEdit(at.range(o.span), new_name) for o in index.references(found)]
    return types.WorkspaceEdit(changes={at.uri: edits})


def name_problem(analysis: Analysis, target: Occurrence, new: str) -> str | None:
    """Why `new` cannot replace `target`'s name, or None."""
    assert analysis.index is not None
    if IDENTIFIER.fullmatch(new) is None:
        return f"'{new}' is not a name: use letters, digits and '_', not starting with a digit"
    if new in RESERVED:
        return f"'{new}' is a reserved word"
    if new == target.name:
        return None
    if target.kind == "value":
        taken = new in analysis.index.values(target.owner or "")
        return f"the input '{target.owner}' already has a value '{new}'" if taken else None
    if new == OBSTACLE:
        return f"'{OBSTACLE}' is the built-in region of all '#' cells"
    other = analysis.index.declared.get(new)
    if other is not None:
        return f"'{new}' is already the name of a {other.kind} (line {other.span.line})"
    return None
