"""One version of one open document, through the front end: what every feature reads.

The front end runs as it is (`frontend.analyse`: parse, resolve, lint); the syntax tree it
keeps is indexed for navigation. The checks that need the abstraction or synthesis are not
run here: they run on save, in another process (`schedule.py`, `checks.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

from swarmspec import frontend
from swarmspec.diagnostics import Diagnostic
from swarmspec.frontend import syntax as sx
from swarmspec.lsp import index
from swarmspec.mission import Mission
from swarmspec.source import SourceFile


@dataclass(frozen=True)
class Analysis:
    uri: str
    version: int | None
    source: SourceFile
    front: frontend.FrontEndResult
    index: index.Index | None
    """None when the text does not parse."""

    @property
    def tree(self) -> sx.File | None:
        return self.front.tree

    @property
    def mission(self) -> Mission | None:
        return self.front.mission

    @property
    def diagnostics(self) -> tuple[Diagnostic, ...]:
        return self.front.diagnostics


def analyse(uri: str, name: str, text: str, version: int | None) -> Analysis:
    """The front end's view of `text`; `name` is the file name diagnostics carry."""
    source = SourceFile(name, text)
    front = frontend.analyse(source)
    found = index.build(front.tree) if front.tree is not None else None
    return Analysis(uri, version, front.source, front, found)
