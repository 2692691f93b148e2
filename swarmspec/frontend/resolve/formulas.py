"""Assumptions and guarantees: atoms resolved to what they name, defines expanded, each
clause classified into its GR(1) class."""

from __future__ import annotations

import functools
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, replace

from swarmspec import formula as fm
from swarmspec.diagnostics import Diagnostic, Note, Span, error
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.resolve.context import Context
from swarmspec.frontend.resolve.gr1 import classify
from swarmspec.frontend.resolve.regions import Regions
from swarmspec.limits import MAX_DEFINE_DEPTH, MAX_EXPANDED_NESTING, MAX_EXPANDED_SIZE
from swarmspec.mission import Clause, Formation, Input


@dataclass(frozen=True)
class Scope:
    """What the names in a formula can refer to."""

    regions: Regions
    formations: Mapping[str, Formation]
    inputs: Mapping[str, Input]
    defines: Mapping[str, sx.DefineStmt]

    def names(self) -> Iterator[str]:
        """Every name a formula may use (lazily: read only when a hint needs it)."""
        yield from self.regions.names()
        yield from self.formations
        yield from self.inputs
        yield from self.defines


def clauses(ctx: Context, scope: Scope) -> tuple[tuple[Clause, ...], tuple[Clause, ...]]:
    """The assumptions and the guarantees, resolved and classified; unused defines are
    resolved too, so that their errors are reported."""
    expander = _Expander(ctx, scope)
    assumptions: list[Clause] = []
    guarantees: list[Clause] = []
    for stmt in ctx.statements(sx.ClauseStmt):
        clause = expander.clause(stmt)
        if clause is not None:
            (assumptions if stmt.role == "assume" else guarantees).append(clause)
    for name, define in scope.defines.items():
        if name not in expander.used_defines and expander.small_enough(define.formula,
                                                                      define.span, name):
            expander.formula(define.formula, [name])
    return tuple(assumptions), tuple(guarantees)


class _Expander:
    """Resolves formulas in one scope, remembering which defines were expanded."""

    def __init__(self, ctx: Context, scope: Scope) -> None:
        self.ctx = ctx
        self.scope = scope
        self.used_defines: set[str] = set()

    @functools.cached_property
    def source_lines(self) -> list[str]:
        return self.ctx.source_text.split("\n")

    def text_of(self, span: Span) -> str:
        """The formula exactly as the user wrote it."""
        lines = self.source_lines[span.line - 1:span.end_line]
        lines[-1] = lines[-1][:span.end_column - 1]
        lines[0] = lines[0][span.column - 1:]
        return "\n".join(lines)

    @functools.cached_property
    def define_sizes(self) -> dict[str, int]:
        """Define -> operators and atoms once expanded, saturated at MAX_EXPANDED_SIZE + 1.

        Counted without expanding, each define once, in dependency order (an iterative
        depth-first search: chains may be long), so linear in the file; a define on a cycle
        counts 1 where it recurs (expansion reports the cycle)."""
        sizes: dict[str, int] = {}
        for root in self.scope.defines:
            stack: list[tuple[str, bool]] = [(root, False)]
            on_path: set[str] = set()
            while stack:
                name, ready = stack.pop()
                if name in sizes:
                    continue
                if ready:
                    on_path.discard(name)
                    sizes[name] = self._size(self.scope.defines[name].formula, sizes)
                    continue
                on_path.add(name)
                stack.append((name, True))
                stack.extend((d, False) for d in self._uses(name)
                             if d not in sizes and d not in on_path)
        return sizes

    def _uses(self, define: str) -> set[str]:
        """The defines `define` names directly."""
        return {a.name for a in fm.atoms(self.scope.defines[define].formula)
                if a.name in self.scope.defines}

    def _size(self, f: fm.Formula, sizes: dict[str, int]) -> int:
        total = 0
        for node in fm.walk(f):
            if isinstance(node, fm.Atom) and node.name in self.scope.defines:
                total += sizes.get(node.name, 1)
            else:
                total += 1
            if total > MAX_EXPANDED_SIZE:
                return MAX_EXPANDED_SIZE + 1
        return total

    def small_enough(self, f: fm.Formula, span: Span, define: str | None = None) -> bool:
        """False if `f` would expand to more than MAX_EXPANDED_SIZE nodes, with E214 for a
        clause, and for a define only where the excess starts (each define it uses fits)."""
        sizes = self.define_sizes
        if (sizes[define] if define else self._size(f, sizes)) <= MAX_EXPANDED_SIZE:
            return True
        if define is not None and any(sizes[d] > MAX_EXPANDED_SIZE for d in self._uses(define)):
            return False  # a define it uses is too large already, and is reported
        used = {a.name for a in fm.atoms(f) if a.name in self.scope.defines}
        heaviest = sorted(used, key=lambda n: (-sizes[n], n))[:1]
        notes = [Note(f"'{name}' alone expands to "
                      + (f"more than {MAX_EXPANDED_SIZE:,}" if sizes[name] > MAX_EXPANDED_SIZE
                         else f"{sizes[name]:,}") + " operators and atoms",
                      self.scope.defines[name].name.span) for name in heaviest]
        what = f"define '{define}'" if define else "this formula"
        self.ctx.report(error(
            "E214", f"with its defines expanded {what} has more than {MAX_EXPANDED_SIZE:,} "
                    "operators and atoms (the limit)", span, notes=notes,
            suggestion="a define is copied wherever it is used, so a define using another one "
                       "twice doubles in size: use fewer copies, or state the condition once "
                       "as its own define used directly in the formula"))
        return False

    def clause(self, stmt: sx.ClauseStmt) -> Clause | None:
        if not self.small_enough(stmt.formula, stmt.formula.span):
            return None
        resolved = self.formula(stmt.formula, [])
        if resolved is None:
            return None
        nesting = fm.depth(resolved)
        if nesting > MAX_EXPANDED_NESTING:
            self.ctx.report(error("E005", f"with its defines expanded this formula is nested "
                                          f"{nesting} levels deep; the limit is "
                                          f"{MAX_EXPANDED_NESTING}", stmt.formula.span,
                                  suggestion="use fewer or smaller defines in it"))
            return None
        clause = classify(resolved, stmt.role, self.text_of(stmt.formula.span), stmt.span)
        if isinstance(clause, Diagnostic):
            self.ctx.report(clause)
            return None
        return clause

    def formula(self, f: fm.Formula, expanding: list[str]) -> fm.Formula | None:
        """Resolve atoms and expand defines; None (with diagnostics) on any unknown name.

        `expanding` is the chain of defines being expanded, outermost first."""
        self.used_defines |= set(expanding)
        ok = True

        def leaf(node: fm.Atom | fm.Compare | fm.Const) -> fm.Formula:
            nonlocal ok
            if isinstance(node, fm.Const):
                return node
            if isinstance(node, fm.Compare):
                checked = self.compare(node)
                ok = ok and checked
                return node
            resolved = self.atom(node, expanding)
            if resolved is None:
                ok = False
                return node
            return resolved

        out = fm.map_leaves(f, leaf)
        return out if ok else None

    def atom(self, node: fm.Atom, expanding: list[str]) -> fm.Formula | None:
        name = node.name
        scope = self.scope
        if name in scope.regions:
            return replace(node, kind="region")
        if name in scope.formations:
            return replace(node, kind="formation")
        if name in scope.inputs:
            if not scope.inputs[name].is_bool:
                values = scope.inputs[name].domain
                self.ctx.report(error("E210", f"'{name}' is an enumerated input, not a bool",
                                      node.span, suggestion=f"compare it with a value, e.g. "
                                                            f"'{name} == {values[0]}'"))
                return None
            return replace(node, kind="input")
        if name in scope.defines:
            return self.define(node, expanding)
        self.ctx.unknown(sx.Name(name, node.span), "name", scope.names())
        return None

    def define(self, node: fm.Atom, expanding: list[str]) -> fm.Formula | None:
        """The define `node` names, expanded, unless the chain is too deep or a cycle."""
        name = node.name
        if len(expanding) >= MAX_DEFINE_DEPTH:
            self.ctx.report_once(error(
                "E213", f"defines refer to defines more than {MAX_DEFINE_DEPTH} levels deep",
                node.span, notes=[Note(" -> ".join([*expanding[:3], "...", name]))],
                suggestion="flatten the chain of defines"))
            return None
        if name in expanding:
            self.ctx.report(error("E211", f"define '{name}' refers to itself", node.span,
                                  notes=[Note(" -> ".join([*expanding, name]))]))
            return None
        self.used_defines.add(name)
        return self.formula(self.scope.defines[name].formula, [*expanding, name])

    def compare(self, node: fm.Compare) -> bool:
        """`input == value` (or `!=`): an enumerated input and one of its values."""
        declared = self.scope.inputs.get(node.name)
        if declared is None:
            kind = self.ctx.kind_of(node.name)
            if kind:
                self.ctx.report(error("E209", f"only inputs can be compared with a value; "
                                              f"'{node.name}' is a {kind}", node.span))
            else:
                self.ctx.unknown(sx.Name(node.name, node.span), "input", self.scope.inputs)
            return False
        if declared.is_bool:
            self.ctx.report(error("E208", f"'{node.name}' is a bool input and cannot be "
                                          f"compared with '{node.value}'", node.span,
                                  suggestion=f"write '{node.name}' or '!{node.name}'"))
            return False
        if node.value not in declared.domain:
            self.ctx.report(error("E207", f"'{node.value}' is not a value of input "
                                          f"'{node.name}'", node.value_span,
                                  suggestion=self.ctx.suggest(node.value, f"value of {node.name}",
                                                              map(str, declared.domain))
                                  or f"the values are: {', '.join(map(str, declared.domain))}"))
            return False
        return True
