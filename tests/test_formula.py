"""The formula AST's one semantics (`formula.fold` in an algebra) and its printer."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from missions import SMALL_MAP, layout_free

from swarmspec import formula as fm
from swarmspec.diagnostics import Span
from swarmspec.monitor import semantics
from swarmspec.monitor.semantics import Atoms
from swarmspec.record import Letter

SPAN = Span.point("t", 1, 1)
A, B = fm.Atom("a", SPAN), fm.Atom("b", SPAN)


def leaf_of(env: dict[tuple[bool, str], bool]) -> Callable[[fm.Atom | fm.Compare, bool], bool]:
    return lambda atom, primed: env[(primed, atom.name)]


def test_evaluate_with_next() -> None:
    f = fm.Implies(A, fm.Next(B, SPAN), SPAN)
    assert fm.evaluate(f, leaf_of({(False, "a"): True, (True, "b"): False})) is False
    assert fm.evaluate(f, leaf_of({(False, "a"): False, (True, "b"): False})) is True
    assert fm.evaluate(fm.Iff(A, B, SPAN), leaf_of({(False, "a"): True, (False, "b"): True}))


def test_the_same_fold_over_arrays_agrees_with_bools() -> None:
    f = fm.Or(fm.Not(fm.And(A, B, SPAN), SPAN), fm.Iff(A, fm.Next(B, SPAN), SPAN), SPAN)
    values = {"a": np.array([False, False, True, True]), "b": np.array([False, True, False, True])}
    arrays = fm.fold(f, lambda atom, primed: values[atom.name], fm.bitwise(np.array, np.equal))
    for k in range(4):
        def leaf(atom: fm.Atom | fm.Compare, primed: bool, k: int = k) -> bool:
            return bool(values[atom.name][k])
        expected = fm.evaluate(f, leaf)
        assert bool(arrays[k]) is expected


def test_fold_rejects_temporal_operators_left_in_a_body() -> None:
    import pytest

    with pytest.raises(ValueError, match="temporal operator"):
        fm.evaluate(fm.Always(A, SPAN), lambda atom, primed: True)


def test_to_text_keeps_precedence() -> None:
    f = fm.And(fm.Or(A, B, SPAN), fm.Not(fm.Next(A, SPAN), SPAN), SPAN)
    assert fm.to_text(f) == "(a | b) & !next a"


# --- properties: the printer reads back, and the monitor's own semantics agrees ---------------

NAMES = ("a", "b", "home", "nextstep")  # `nextstep` starts like a keyword
UNARY_NODES = (fm.Not, fm.Next, fm.Always, fm.Eventually)
BINARY_NODES = (fm.And, fm.Or, fm.Implies, fm.Iff)


def _prefix(node: type[fm.Not | fm.Next | fm.Always | fm.Eventually],
            operand: fm.Formula) -> fm.Formula:
    return node(operand, SPAN)


def _infix(node: type[fm.And | fm.Or | fm.Implies | fm.Iff], left: fm.Formula,
           right: fm.Formula) -> fm.Formula:
    return node(left, right, SPAN)


def _compare(name: str, op: str, value: str) -> fm.Formula:
    return fm.Compare(name, op, value, SPAN, SPAN)


def formulas(leaves: st.SearchStrategy[fm.Formula],
             prefix: tuple[type[fm.Not | fm.Next | fm.Always | fm.Eventually], ...],
             max_leaves: int = 12) -> st.SearchStrategy[fm.Formula]:
    """Random formulas over `leaves`, with the `prefix` operators and every binary one."""
    return st.recursive(leaves, lambda inner: st.one_of(
        st.builds(_prefix, st.sampled_from(prefix), inner),
        st.builds(_infix, st.sampled_from(BINARY_NODES), inner, inner)), max_leaves=max_leaves)


ANY_LEAF: st.SearchStrategy[fm.Formula] = st.one_of(
    st.sampled_from(NAMES).map(lambda name: fm.Atom(name, SPAN)),
    st.booleans().map(lambda value: fm.Const(value, SPAN)),
    st.builds(_compare, st.just("mode"), st.sampled_from(fm.COMPARISONS),
              st.sampled_from(("idle", "search"))),
)


def parsed(text: str) -> fm.Formula:
    from swarmspec.frontend import syntax as sx
    from swarmspec.frontend.parser import parse

    result = parse(f"guarantee {text}\n", "t.swarm")
    assert result.tree is not None, [d.message for d in result.diagnostics]
    (stmt,) = result.tree.statements
    assert isinstance(stmt, sx.ClauseStmt)
    return stmt.formula


@settings(max_examples=200, deadline=None)
@given(formulas(ANY_LEAF, UNARY_NODES))
def test_to_text_parses_back_to_the_same_formula(f: fm.Formula) -> None:
    assert layout_free(parsed(fm.to_text(f))) == layout_free(f)


def test_the_operator_table_covers_every_operator_node() -> None:
    assert [op.node for op in fm.OPERATORS if op.arity == 1] == list(fm.Unary)
    assert {op.node for op in fm.OPERATORS if op.arity == 2} == set(fm.Binary)
    assert [op.precedence for op in fm.OPERATORS] == sorted(op.precedence for op in fm.OPERATORS)
    assert fm.FORMULA < min(op.precedence for op in fm.OPERATORS) < fm.PRIMARY


def test_to_text_writes_chains_as_it_always_has() -> None:
    """Left-nested chains keep their parentheses (messages quote them); a same-level right
    operand of a left-associative operator keeps them too, or it would read back otherwise."""
    c = fm.Atom("c", SPAN)
    assert fm.to_text(fm.And(fm.And(A, B, SPAN), c, SPAN)) == "(a & b) & c"
    assert fm.to_text(fm.And(A, fm.And(B, c, SPAN), SPAN)) == "a & (b & c)"
    assert fm.to_text(fm.Implies(A, fm.Implies(B, c, SPAN), SPAN)) == "a -> b -> c"
    assert fm.to_text(fm.Implies(fm.Implies(A, B, SPAN), c, SPAN)) == "(a -> b) -> c"
    assert fm.to_text(fm.And(fm.Always(A, SPAN), fm.Not(fm.Eventually(B, SPAN), SPAN),
                             SPAN)) == "(always a) & !(eventually b)"
    assert fm.to_text(fm.Always(fm.Iff(A, fm.Compare("m", "!=", "v", SPAN, SPAN), SPAN),
                                SPAN)) == "always a <-> m != v"


MONITOR_MISSION = SMALL_MAP + """\
region zone = rect (1,0) .. (3,1)
swarm
  robots 3
end
formation line = (-0.35, 0) (0, 0) (0.35, 0)
formation column = (0, -0.35) (0, 0) (0, 0.35)
input battery : bool = true
input mode : {idle, search, rescue}
start home line
guarantee always eventually goal
"""
KINDS = {"home": "region", "goal": "region", "zone": "region", "line": "formation",
         "column": "formation", "battery": "input"}
STATE_LEAF: st.SearchStrategy[fm.Formula] = st.one_of(
    st.sampled_from(sorted(KINDS)).map(lambda name: fm.Atom(name, SPAN, KINDS[name])),
    st.booleans().map(lambda value: fm.Const(value, SPAN)),
    st.builds(_compare, st.just("mode"), st.sampled_from(fm.COMPARISONS),
              st.sampled_from(("idle", "search", "rescue"))),
)
STATE = formulas(STATE_LEAF, (fm.Not,), max_leaves=10)
"""State formulas: no temporal operator."""
BODY = formulas(st.one_of(STATE_LEAF, st.builds(_prefix, st.just(fm.Next), STATE)), (fm.Not,),
                max_leaves=6)
"""Safety bodies: `next` over state formulas, one level deep (as GR(1) allows)."""


@functools.cache
def monitor_atoms() -> Atoms:
    from swarmspec.frontend import load_text

    result = load_text(MONITOR_MISSION, "m.swarm")
    assert result.mission is not None, [d.message for d in result.diagnostics]
    return Atoms(result.mission)


def letters() -> st.SearchStrategy[Letter]:
    return st.builds(
        lambda cell, formation, battery, mode: Letter(
            0, {"battery": battery, "mode": mode}, cell, formation, 0.0, None, ()),
        st.tuples(st.integers(0, 3), st.integers(0, 2)), st.sampled_from(("line", "column")),
        st.booleans(), st.sampled_from(("idle", "search", "rescue")))


@pytest.mark.slow  # hypothesis: hundreds of random formulas
@settings(max_examples=300, deadline=None)
@given(BODY, letters(), letters())
def test_the_monitors_semantics_agrees_with_fold(f: fm.Formula, now: Letter,
                                                 nxt: Letter) -> None:
    atoms = monitor_atoms()

    def leaf(atom: fm.Atom | fm.Compare, primed: bool) -> bool:
        letter = nxt if primed else now
        if isinstance(atom, fm.Compare):  # the atoms' meaning is shared, not under test
            return (letter.inputs[atom.name] == atom.value) is (atom.op == "==")
        return atoms.value(atom, letter)

    assert semantics.holds(f, atoms, now, nxt) is fm.evaluate(f, leaf)
    if not semantics.has_next(f):
        assert semantics.holds(f, atoms, now, None) is fm.evaluate(f, leaf)
