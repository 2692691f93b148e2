"""What every part of the resolver shares: the file, its text, the diagnostics and the names.

Regions, formations, inputs and defines share one namespace: a name is declared
once, in file order, and every later lookup of a name of the wrong kind or of no
kind says what the name is, or what it might have been meant to be.
"""

from __future__ import annotations

import difflib
import functools
import math
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from typing import TypeVar

from swarmspec.diagnostics import Diagnostic, Note, Span, error
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.parser.grammar import KEYWORDS, STATEMENT_KEYWORDS
from swarmspec.limits import MAX_SUGGESTIONS
from swarmspec.mission import OBSTACLE

CONTEXTUAL = frozenset({"x"})
"""Keywords that stay free as names: `x` only separates the two sizes of `workspace`,
where no name can stand, and docs/language.md promises it as a name."""

RESERVED = (KEYWORDS | frozenset(STATEMENT_KEYWORDS)) - CONTEXTUAL
"""Words that cannot name a region, formation, input or define: the grammar's keywords
(`map` included: its block is one terminal, so it is not a keyword terminal)."""

S = TypeVar("S", bound=sx.Statement)


class Lazy(Iterable[str]):
    """Candidate names, gathered the first time they are iterated, then kept."""

    def __init__(self, source: Iterable[str]) -> None:
        self._source: Iterable[str] | None = source
        self._names: frozenset[str] = frozenset()

    def __iter__(self) -> Iterator[str]:
        if self._source is not None:
            self._names, self._source = frozenset(self._source), None
        return iter(self._names)


def did_you_mean(name: str, candidates: Iterable[str]) -> str | None:
    match = difflib.get_close_matches(name, sorted(set(candidates)), n=1, cutoff=0.6)
    return f"did you mean '{match[0]}'?" if match else None


@dataclass(frozen=True)
class Declared:
    """A name in the shared namespace: what it is and where it was declared."""

    kind: str  # "region", "formation", "input" or "define"
    span: Span


@dataclass(frozen=True)
class Context:
    """The pass's shared state: diagnostics and names accumulate here, nothing else does."""

    tree: sx.File
    source_text: str
    diagnostics: list[Diagnostic] = field(default_factory=list)
    names: dict[str, Declared] = field(default_factory=dict)
    reported_codes: set[str] = field(default_factory=set)
    suggestions: dict[tuple[str, str], str | None] = field(default_factory=dict)
    """(name, what it was looked up as) -> the "did you mean" hint, computed once each."""
    listings: dict[str, str] = field(default_factory=dict)
    """Kind of name -> "the regions are: ...", computed once."""

    @property
    def file(self) -> str:
        return self.tree.span.file

    def report(self, diagnostic: Diagnostic) -> None:
        self.diagnostics.append(diagnostic)
        self.reported_codes.add(diagnostic.code)

    def suggest(self, name: str, what: str, candidates: Iterable[str]) -> str | None:
        """`did_you_mean`, once per name and kind of lookup, and for at most MAX_SUGGESTIONS
        names: each costs a pass over every candidate, and a file of thousands of unknown
        names among thousands of declared ones must still lint in linear time."""
        key = (name, what)
        if key not in self.suggestions:
            within = len(self.suggestions) < MAX_SUGGESTIONS
            self.suggestions[key] = did_you_mean(name, candidates) if within else None
        return self.suggestions[key]

    def report_once(self, diagnostic: Diagnostic) -> None:
        """Report `diagnostic` unless one of its code already was (one E213 is enough)."""
        if diagnostic.code not in self.reported_codes:
            self.report(diagnostic)

    @functools.cached_property
    def broken(self) -> tuple[sx.BrokenStmt, ...]:
        """The statements a syntax error blanked out (only in a recovered tree)."""
        return tuple(self.statements(sx.BrokenStmt))

    @functools.cached_property
    def muted_names(self) -> frozenset[str]:
        """Names a broken statement may have declared: no "unknown name" error for them."""
        return frozenset(name for b in self.broken for name in b.names)

    def broke(self, *keywords: str) -> bool:
        """Whether a statement (or block key) starting with one of `keywords` was broken, so
        that "it is missing" would be a consequence of the syntax error, not news."""
        return any(b.keyword in keywords for b in self.broken)

    def statements(self, kind: type[S]) -> list[S]:
        return [s for s in self.tree.statements if isinstance(s, kind)]

    def single(self, kind: type[S], what: str) -> S | None:
        """The one statement of `kind`; a second one is an error pointing at both."""
        found = self.statements(kind)
        for extra in found[1:]:
            self.report(error("E102", f"second {what} statement", extra.span,
                              notes=[Note(f"the first {what} is here", found[0].span)],
                              suggestion=f"a mission has one {what}: remove one of them"))
        return found[0] if found else None

    def declare(self, name: sx.Name, kind: str) -> bool:
        """Add `name` to the namespace; False (with an error) if it cannot be declared."""
        if name.text in RESERVED:
            self.report(error("E202", f"'{name.text}' is a reserved word and cannot name a {kind}",
                              name.span, suggestion=f"choose another name, e.g. '{name.text}_'"))
            return False
        if name.text == OBSTACLE:
            self.report(error("E201", f"'{OBSTACLE}' is the built-in region of all '#' cells",
                              name.span, suggestion="choose another name"))
            return False
        previous = self.names.get(name.text)
        if previous is not None:
            self.report(error(
                "E201", f"duplicate name '{name.text}'", name.span,
                notes=[Note(f"'{name.text}' is first declared here as a {previous.kind}",
                            previous.span)],
                suggestion="names must be unique across regions, formations, inputs and "
                           "defines: rename one of them"))
            return False
        self.names[name.text] = Declared(kind, name.span)
        return True

    def declared_here(self, name: sx.Name) -> bool:
        """`name` is the declaration its name refers to (not a duplicate or a reserved word)."""
        declared = self.names.get(name.text)
        return declared is not None and declared.span == name.span

    def kind_of(self, name: str) -> str | None:
        declared = self.names.get(name)
        return declared.kind if declared else None

    def unknown(self, name: sx.Name, kind: str, candidates: Iterable[str]) -> None:
        """Report `name`, used as a `kind`, as declared otherwise or not at all."""
        if name.text in self.muted_names:
            return  # a broken statement probably declares it: its syntax error says enough
        declared = self.names.get(name.text)
        if declared is not None and declared.kind == kind:
            return  # declared, but its declaration has an error of its own, reported there
        if declared is not None:
            self.report(error("E203", f"'{name.text}' is a {declared.kind}, not a {kind}",
                              name.span, notes=[Note("declared here", declared.span)]))
            return
        code = {"region": "E203", "formation": "E204"}.get(kind, "E205")
        names = Lazy(candidates)  # read only if a hint needs them: lookups may be many
        hint = self.suggest(name.text, kind, names)
        if hint is None and kind != "name":
            if kind not in self.listings:
                shown = sorted(names)
                self.listings[kind] = (
                    f"the {kind}s are: " + ", ".join(shown[:8]) + (", ..." if len(shown) > 8
                                                                    else "")
                    if shown else f"declare the {kind} first")
            hint = self.listings[kind]
        self.report(error(code, f"unknown {kind} '{name.text}'", name.span, suggestion=hint))

    def number(self, n: sx.Number, what: str, *, integer: bool = False) -> float | None:
        """The value of `n`, or None (with an error) if it is infinite or not whole."""
        if not math.isfinite(n.value):
            self.report(error("E405", f"{what} {n.text} is too large to be represented", n.span,
                              suggestion="use a finite number"))
            return None
        if integer and not (n.is_integer or n.value.is_integer()):
            self.report(error("E406", f"{what} must be a whole number, not {n.text}", n.span))
            return None
        return n.value
