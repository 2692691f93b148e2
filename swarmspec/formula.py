"""The formula AST shared by the parser, the resolver and every back end.

The parser produces atoms with `kind == ""`; the resolver expands defines and
fills `kind` in ("region", "formation" or "input"), so later stages never
look names up again. Nodes are frozen and carry their source span.
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterator
from dataclasses import dataclass, replace
from enum import Enum
from typing import Generic, TypeVar, cast

from swarmspec.diagnostics import Span

Value = bool | str
T = TypeVar("T")


@dataclass(frozen=True)
class Const:
    value: bool
    span: Span


@dataclass(frozen=True)
class Atom:
    """A name: region, formation, bool input or define (before resolution)."""

    name: str
    span: Span
    kind: str = ""


@dataclass(frozen=True)
class Compare:
    """`input == value` or `input != value` for an enumerated input."""

    name: str
    op: str  # "==" or "!="
    value: str
    span: Span
    value_span: Span


@dataclass(frozen=True)
class Not:
    operand: Formula
    span: Span


@dataclass(frozen=True)
class And:
    left: Formula
    right: Formula
    span: Span


@dataclass(frozen=True)
class Or:
    left: Formula
    right: Formula
    span: Span


@dataclass(frozen=True)
class Implies:
    left: Formula
    right: Formula
    span: Span


@dataclass(frozen=True)
class Iff:
    left: Formula
    right: Formula
    span: Span


@dataclass(frozen=True)
class Next:
    operand: Formula
    span: Span


@dataclass(frozen=True)
class Always:
    operand: Formula
    span: Span


@dataclass(frozen=True)
class Eventually:
    operand: Formula
    span: Span


Formula = Const | Atom | Compare | Not | And | Or | Implies | Iff | Next | Always | Eventually
Unary = (Not, Next, Always, Eventually)
Binary = (And, Or, Implies, Iff)
TEMPORAL = (Next, Always, Eventually)


def children(f: Formula) -> tuple[Formula, ...]:
    if isinstance(f, Unary):
        return (f.operand,)
    if isinstance(f, Binary):
        return (f.left, f.right)
    return ()


def walk(f: Formula) -> Iterator[Formula]:
    """Every node, pre-order. Iterative: formulas may be deeply nested."""
    stack = [f]
    while stack:
        node = stack.pop()
        yield node
        stack.extend(reversed(children(node)))


def map_leaves(f: Formula, fn: Callable[[Atom | Compare | Const], Formula]) -> Formula:
    """Rebuild `f` with every leaf replaced by `fn(leaf)`."""
    if isinstance(f, Unary):
        return replace(f, operand=map_leaves(f.operand, fn))
    if isinstance(f, Binary):
        return replace(f, left=map_leaves(f.left, fn), right=map_leaves(f.right, fn))
    return fn(f)


def depth(f: Formula) -> int:
    """Nesting depth (a leaf has depth 1). Iterative: formulas may be deeply nested."""
    deepest = 0
    stack = [(f, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        stack.extend((child, d + 1) for child in children(node))
    return deepest


@dataclass(frozen=True)
class Algebra(Generic[T]):
    """A boolean algebra to evaluate formulas in: Python bools, numpy arrays, BDDs, text."""

    const: Callable[[bool], T]
    not_: Callable[[T], T]
    and_: Callable[[T, T], T]
    or_: Callable[[T, T], T]
    iff: Callable[[T, T], T]


BOOLEAN: Algebra[bool] = Algebra(bool, operator.not_, lambda a, b: a and b,
                                 lambda a, b: a or b, operator.eq)
"""Truth values."""


def bitwise(const: Callable[[bool], T], iff: Callable[[T, T], T]) -> Algebra[T]:
    """An algebra whose values have `~`, `&` and `|` (numpy boolean arrays, BDDs)."""
    # operator's typeshed signatures speak of its own protocols, not of T
    not_ = cast(Callable[[T], T], operator.invert)
    and_ = cast(Callable[[T, T], T], operator.and_)
    or_ = cast(Callable[[T, T], T], operator.or_)
    return Algebra(const, not_, and_, or_, iff)


def fold(f: Formula, leaf: Callable[[Atom | Compare, bool], T], algebra: Algebra[T],
         primed: bool = False) -> T:
    """The value of a state or safety formula in `algebra`: `leaf(atom, primed)` gives each
    atom, `primed` meaning under `next` (which distributes over the boolean operators).

    This is the formula semantics of swarmspec: the BDD game, the explicit game, lint and the
    TuLiP back end all evaluate formulas through it (the monitor keeps its own on purpose)."""
    if isinstance(f, Const):
        return algebra.const(f.value)
    if isinstance(f, (Atom, Compare)):
        return leaf(f, primed)
    if isinstance(f, Not):
        return algebra.not_(fold(f.operand, leaf, algebra, primed))
    if isinstance(f, Next):
        return fold(f.operand, leaf, algebra, True)
    if isinstance(f, (Always, Eventually)):
        raise ValueError("temporal operator left in a clause body")
    a = fold(f.left, leaf, algebra, primed)
    b = fold(f.right, leaf, algebra, primed)
    if isinstance(f, And):
        return algebra.and_(a, b)
    if isinstance(f, Or):
        return algebra.or_(a, b)
    if isinstance(f, Implies):
        return algebra.or_(algebra.not_(a), b)
    return algebra.iff(a, b)


def evaluate(f: Formula, leaf: Callable[[Atom | Compare, bool], bool]) -> bool:
    """Truth of a state or safety formula, each atom's value given by `leaf(atom, primed)`."""
    return fold(f, leaf, BOOLEAN)


def has_temporal(f: Formula) -> bool:
    return any(isinstance(n, TEMPORAL) for n in walk(f))


def atoms(f: Formula) -> Iterator[Atom | Compare]:
    for n in walk(f):
        if isinstance(n, (Atom, Compare)):
            yield n


# --- the operator table --------------------------------------------------------------------
# How each operator is spelled and how tightly it binds: the printer below and the parser's
# pre-parse nesting scan (frontend/parser/recovery.py) read it; tests/test_parse.py checks
# it against grammars/swarm.lark, which is what the parser actually accepts.

Operation = Not | And | Or | Implies | Iff | Next | Always | Eventually
"""The formula nodes that are operators (the others are leaves)."""


class Fixity(Enum):
    PREFIX = "prefix"
    LEFT = "infix, left-associative"
    """`a & b & c` is `(a & b) & c`."""
    RIGHT = "infix, right-associative"
    """`a -> b -> c` is `a -> (b -> c)`."""


FORMULA = 0
"""The precedence of a whole formula (the grammar's `?formula`): what parentheses hold, and
what `always` and `eventually` take as their operand."""


@dataclass(frozen=True)
class Operator:
    node: type[Operation]
    spellings: tuple[str, ...]
    """Every spelling the grammar accepts, the canonical one (the printer's) first."""
    precedence: int
    """The grammar level the operator stands at, loosest (1) to tightest: higher binds
    tighter."""
    fixity: Fixity
    takes_rest: bool = False
    """(Prefix operators) The operand is the whole rest of the formula, not just the next
    operand: `always a -> b` is `always (a -> b)`."""

    @property
    def canonical(self) -> str:
        return self.spellings[0]

    @property
    def aliases(self) -> tuple[str, ...]:
        return self.spellings[1:]

    @property
    def arity(self) -> int:
        return 1 if self.fixity is Fixity.PREFIX else 2

    @property
    def operand_precedence(self) -> int:
        """(Prefix operators) The level the operand is parsed at."""
        return FORMULA if self.takes_rest else self.precedence

    @property
    def binding(self) -> int:
        """How tightly an expression under this operator holds together as another one's
        operand: a prefix operator taking the rest of the formula binds as loosely as that."""
        return self.operand_precedence if self.fixity is Fixity.PREFIX else self.precedence


OPERATORS: tuple[Operator, ...] = (
    Operator(Iff, ("<->",), 1, Fixity.LEFT),
    Operator(Implies, ("->",), 2, Fixity.RIGHT),
    Operator(Or, ("|", "or"), 3, Fixity.LEFT),
    Operator(And, ("&", "and"), 4, Fixity.LEFT),
    Operator(Not, ("!", "not"), 5, Fixity.PREFIX),
    Operator(Next, ("next", "X"), 5, Fixity.PREFIX),
    Operator(Always, ("always", "[]", "G"), 5, Fixity.PREFIX, takes_rest=True),
    Operator(Eventually, ("eventually", "<>", "F"), 5, Fixity.PREFIX, takes_rest=True),
)
"""Every operator of the formula language, loosest first."""

OPERATOR: dict[type[Formula], Operator] = {op.node: op for op in OPERATORS}

PRIMARY = max(op.precedence for op in OPERATORS) + 1
"""The precedence of a leaf (atom, comparison, constant) or a parenthesized formula."""

COMPARISONS: tuple[str, ...] = ("==", "!=")
"""The spellings of `Compare.op`."""

CONSTANTS: dict[bool, str] = {True: "true", False: "false"}
"""The spellings of `Const.value`."""


def to_text(f: Formula) -> str:
    """Canonical, fully readable text of a formula (used in messages and docs); it parses
    back to the same formula."""
    if isinstance(f, Const):
        return CONSTANTS[f.value]
    if isinstance(f, Atom):
        return f.name
    if isinstance(f, Compare):
        return f"{f.name} {f.op} {f.value}"
    op = OPERATOR[type(f)]
    if isinstance(f, Unary):
        word = op.canonical
        space = " " if word[-1].isalnum() else ""  # `!a`, `next a`
        return f"{word}{space}{_wrap(f.operand, op.operand_precedence)}"
    # A chain of one level keeps its parentheses, `(a & b) & c`, except along a right-
    # associative operator (`a -> b -> c`); the right operand of a left-associative one must
    # keep them, or `a & (b & c)` would read back as `(a & b) & c`.
    right = op.precedence if op.fixity is Fixity.RIGHT else op.precedence + 1
    return f"{_wrap(f.left, op.precedence + 1)} {op.canonical} {_wrap(f.right, right)}"


def _wrap(f: Formula, min_prec: int) -> str:
    """`f` as an operand that must bind at least as tightly as `min_prec`."""
    text = to_text(f)
    op = OPERATOR.get(type(f))
    binding = PRIMARY if op is None else op.binding
    return f"({text})" if binding < min_prec else text
