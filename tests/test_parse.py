"""The parser: every construct of the language contract, one test (at least) each."""

from __future__ import annotations

import pytest
from lark import Lark

from swarmspec import formula as fm
from swarmspec.frontend import syntax as sx
from swarmspec.frontend.parser import parse


def tree(text: str) -> sx.File:
    result = parse(text, "t.swarm")
    assert result.diagnostics == (), [d.message for d in result.diagnostics]
    assert result.tree is not None
    return result.tree


def only_statement(text: str) -> sx.Statement:
    statements = tree(text).statements
    assert len(statements) == 1
    return statements[0]


def shape(f: fm.Formula) -> object:
    """A formula as nested tuples: easy to compare, easy to read in a failure."""
    if isinstance(f, fm.Atom):
        return f.name
    if isinstance(f, fm.Const):
        return f.value
    if isinstance(f, fm.Compare):
        return (f.op, f.name, f.value)
    names = {fm.Not: "not", fm.Next: "next", fm.Always: "always", fm.Eventually: "eventually",
             fm.And: "and", fm.Or: "or", fm.Implies: "->", fm.Iff: "<->"}
    return (names[type(f)], *(shape(c) for c in fm.children(f)))


def formula(text: str) -> object:
    stmt = only_statement(f"guarantee {text}\n")
    assert isinstance(stmt, sx.ClauseStmt)
    return shape(stmt.formula)


# --- statements ---------------------------------------------------------------

def test_mission() -> None:
    stmt = only_statement("mission paper_case\n")
    assert isinstance(stmt, sx.MissionStmt) and stmt.name.text == "paper_case"


def test_workspace() -> None:
    stmt = only_statement("workspace 5 x 4 cell 0.5\n")
    assert isinstance(stmt, sx.WorkspaceStmt)
    assert (stmt.columns.value, stmt.rows.value, stmt.cell_size.value) == (5, 4, 0.5)


def test_map_rows_keep_their_columns() -> None:
    stmt = only_statement("map\n  . # G\n  H..\nend\n")
    assert isinstance(stmt, sx.MapStmt)
    assert [row.glyphs for row in stmt.rows] == [".#G", "H.."]
    assert stmt.rows[0].columns == (3, 5, 7)
    assert stmt.rows[1].columns == (3, 4, 5)
    assert stmt.rows[0].span.line == 2


def test_map_hash_is_an_obstacle_not_a_comment() -> None:
    stmt = only_statement("map   # the floor\n  # # .\nend  # done\n")
    assert isinstance(stmt, sx.MapStmt)
    assert [row.glyphs for row in stmt.rows] == ["##."]


def test_legend() -> None:
    stmt = only_statement("legend\n  H = home\n\n  # a comment\n  G = goal   # trailing\nend\n")
    assert isinstance(stmt, sx.LegendStmt)
    assert [(e.glyph.char, e.region.text) for e in stmt.entries] == [("H", "home"), ("G", "goal")]


@pytest.mark.parametrize("glyph", ["x", "G", "F", "X", "e", "*", "1", "@", "ü", "(", "-"])
def test_legend_glyphs_are_contextual(glyph: str) -> None:
    stmt = only_statement(f"legend\n  {glyph} = r\nend\n")
    assert isinstance(stmt, sx.LegendStmt)
    assert stmt.entries[0].glyph.char == glyph


def region_expr(text: str) -> sx.RegionExpr:
    stmt = only_statement(f"region r = {text}\n")
    assert isinstance(stmt, sx.RegionStmt)
    return stmt.expr


def test_region_cells() -> None:
    expr = region_expr("cells (1,0) (2, 0) ( 3 , 0 )")
    assert isinstance(expr, sx.RegionCells)
    assert [(c.column.value, c.row.value) for c in expr.cells] == [(1, 0), (2, 0), (3, 0)]


def test_region_rect() -> None:
    expr = region_expr("rect (3,2) .. (0,0)")
    assert isinstance(expr, sx.RegionRect)
    assert (expr.low.column.value, expr.high.row.value) == (3, 0)


def test_region_operators_and_precedence() -> None:
    expr = region_expr("a | b & !c")
    assert isinstance(expr, sx.RegionUnion)
    assert isinstance(expr.right, sx.RegionInter)
    assert isinstance(expr.right.right, sx.RegionComplement)
    assert isinstance(region_expr("not a"), sx.RegionComplement)
    grouped = region_expr("(a | b) & cells (0,0)")
    assert isinstance(grouped, sx.RegionInter) and isinstance(grouped.left, sx.RegionUnion)
    assert isinstance(grouped.right, sx.RegionCells)
    ref = region_expr("home")
    assert isinstance(ref, sx.RegionRef) and ref.name.text == "home"


def test_swarm_block() -> None:
    stmt = only_statement("swarm\n  robots 3\n  radius 0.05   # m\n\n  max_speed 5.0\n"
                          "  dynamics single_integrator\nend\n")
    assert isinstance(stmt, sx.BlockStmt) and stmt.kind == "swarm"
    assert [e.key.text for e in stmt.entries] == ["robots", "radius", "max_speed", "dynamics"]
    assert isinstance(stmt.entries[3].value, sx.Name)


def test_control_block() -> None:
    stmt = only_statement("control\n  settle_time 4.0\n  mu 1.5\n  goal_tolerance 0.15\n"
                          "  formation_tolerance 0.05\n  slack_weight 10\nend\n")
    assert isinstance(stmt, sx.BlockStmt) and stmt.kind == "control"
    assert len(stmt.entries) == 5


def test_empty_blocks_parse() -> None:
    assert [type(s) for s in tree("swarm\nend\ncontrol\nend\nlegend\nend\n").statements] == \
        [sx.BlockStmt, sx.BlockStmt, sx.LegendStmt]


def test_formation() -> None:
    stmt = only_statement("formation triangle = (0, 0.3) (-0.26, -0.15) (0.26, -0.15)\n")
    assert isinstance(stmt, sx.FormationStmt)
    assert [(p.x.value, p.y.value) for p in stmt.offsets] == [(0, 0.3), (-0.26, -0.15),
                                                              (0.26, -0.15)]


def test_only_one_and_several() -> None:
    one = only_statement("only horizon in corridor\n")
    assert isinstance(one, sx.OnlyStmt)
    assert [f.text for f in one.formations] == ["horizon"] and one.region.text == "corridor"
    two = only_statement("only horizon, vertical in corridor\n")
    assert isinstance(two, sx.OnlyStmt) and [f.text for f in two.formations] == ["horizon",
                                                                                 "vertical"]


@pytest.mark.parametrize("text, domain, initial", [
    ("input battery : bool = true", None, "true"),
    ("input battery : bool = false", None, "false"),
    ("input battery : bool", None, None),
    ("input mode : {idle, search, rescue} = search", ("idle", "search", "rescue"), "search"),
    ("input mode : {idle, search}", ("idle", "search"), None),
])
def test_input(text: str, domain: tuple[str, ...] | None, initial: str | None) -> None:
    stmt = only_statement(text + "\n")
    assert isinstance(stmt, sx.InputStmt)
    assert (tuple(v.text for v in stmt.domain) if stmt.domain is not None else None) == domain
    assert (stmt.initial.text if stmt.initial else None) == initial


def test_define() -> None:
    stmt = only_statement("define ready = battery & !home\n")
    assert isinstance(stmt, sx.DefineStmt) and stmt.name.text == "ready"
    assert shape(stmt.formula) == ("and", "battery", ("not", "home"))


def test_start_region_and_cell() -> None:
    region = only_statement("start home vertical\n")
    assert isinstance(region, sx.StartStmt) and isinstance(region.where, sx.Name)
    cell = only_statement("start (0, 4) vertical\n")
    assert isinstance(cell, sx.StartStmt) and isinstance(cell.where, sx.CellRef)
    assert cell.formation.text == "vertical"


def test_assume_and_guarantee() -> None:
    statements = tree("assume always eventually battery\nguarantee always !obstacle\n").statements
    assert [s.role for s in statements if isinstance(s, sx.ClauseStmt)] == ["assume",
                                                                            "guarantee"]


# --- operator spellings -------------------------------------------------------------

@pytest.mark.parametrize("text, expected", [
    ("!a", ("not", "a")),
    ("not a", ("not", "a")),
    ("a & b", ("and", "a", "b")),
    ("a and b", ("and", "a", "b")),
    ("a | b", ("or", "a", "b")),
    ("a or b", ("or", "a", "b")),
    ("a -> b", ("->", "a", "b")),
    ("a <-> b", ("<->", "a", "b")),
    ("next a", ("next", "a")),
    ("X a", ("next", "a")),
    ("always a", ("always", "a")),
    ("[] a", ("always", "a")),
    ("G a", ("always", "a")),
    ("eventually a", ("eventually", "a")),
    ("<> a", ("eventually", "a")),
    ("F a", ("eventually", "a")),
    ("true", True),
    ("false", False),
    ("mode == search", ("==", "mode", "search")),
    ("mode != search", ("!=", "mode", "search")),
    ("(a)", "a"),
])
def test_operator_spellings(text: str, expected: object) -> None:
    assert formula(text) == expected


@pytest.mark.parametrize("text, expected", [
    # not binds tightest
    ("!a & b", ("and", ("not", "a"), "b")),
    ("not a and b", ("and", ("not", "a"), "b")),
    # then and, then or
    ("a & b | c & d", ("or", ("and", "a", "b"), ("and", "c", "d"))),
    ("a | b & c", ("or", "a", ("and", "b", "c"))),
    ("a & b & c", ("and", ("and", "a", "b"), "c")),
    # implies: looser than or, right-associative
    ("a | b -> c", ("->", ("or", "a", "b"), "c")),
    ("a -> b -> c", ("->", "a", ("->", "b", "c"))),
    # iff: loosest
    ("a -> b <-> c", ("<->", ("->", "a", "b"), "c")),
    ("a <-> b -> c", ("<->", "a", ("->", "b", "c"))),
    # next binds like not
    ("next a & b", ("and", ("next", "a"), "b")),
    ("!next a", ("not", ("next", "a"))),
    ("next !a", ("next", ("not", "a"))),
    # always / eventually apply to the rest of the formula
    ("always a -> b", ("always", ("->", "a", "b"))),
    ("always a & b <-> c", ("always", ("<->", ("and", "a", "b"), "c"))),
    ("eventually a | b", ("eventually", ("or", "a", "b"))),
    ("a & always b | c", ("and", "a", ("always", ("or", "b", "c")))),
    ("always eventually a & b", ("always", ("eventually", ("and", "a", "b")))),
    ("G F a", ("always", ("eventually", "a"))),
    ("[] <> a", ("always", ("eventually", "a"))),
    ("always (!battery & home -> next battery)",
     ("always", ("->", ("and", ("not", "battery"), "home"), ("next", "battery")))),
    # parentheses group
    ("(a | b) & c", ("and", ("or", "a", "b"), "c")),
    ("(always a) & b", ("and", ("always", "a"), "b")),
    ("a & (b -> c)", ("and", "a", ("->", "b", "c"))),
])
def test_precedence(text: str, expected: object) -> None:
    assert formula(text) == expected


# --- lexical rules -----------------------------------------------------------------

@pytest.mark.parametrize("name", ["class", "None", "__import__", "def", "lambda", "self",
                                  "x", "_", "A1_b2", "__init__", "print", "True"])
def test_python_keywords_and_dunders_are_names(name: str) -> None:
    stmt = only_statement(f"region {name} = cells (0,0)\n")
    assert isinstance(stmt, sx.RegionStmt) and stmt.name.text == name
    assert formula(f"always ({name} -> next !{name})") == ("always", ("->", name,
                                                                       ("next", ("not", name))))


def test_x_is_a_keyword_only_in_workspace() -> None:
    statements = tree("workspace 3 x 2 cell 1\ninput x : {a, b}\nguarantee always (x == a)\n"
                      ).statements
    assert isinstance(statements[1], sx.InputStmt) and statements[1].name.text == "x"


@pytest.mark.parametrize("text, value", [
    ("1", 1.0), ("-2", -2.0), ("+3", 3.0), ("0.35", 0.35), ("-0.35", -0.35), (".5", 0.5),
    ("5.", 5.0), ("1e-1", 0.1), ("2.5E+2", 250.0), ("-1e3", -1000.0),
])
def test_numbers(text: str, value: float) -> None:
    stmt = only_statement(f"formation f = ({text}, 0)\n")
    assert isinstance(stmt, sx.FormationStmt)
    assert stmt.offsets[0].x.value == pytest.approx(value)
    assert stmt.offsets[0].x.text == text


def test_comments_blank_lines_and_whitespace() -> None:
    text = ("# leading comment\n\n\n   \nmission m   # trailing comment\n\t\n"
            "workspace\t2 x 2 cell 1   \n# last\n")
    assert [type(s) for s in tree(text).statements] == [sx.MissionStmt, sx.WorkspaceStmt]


def test_no_final_newline_and_crlf() -> None:
    assert len(tree("mission m\nworkspace 2 x 2 cell 1").statements) == 2
    crlf = tree("mission m\r\nmap\r\n . #\r\n . .\r\nend\r\nguarantee always a\r\n")
    map_stmt = crlf.statements[1]
    assert isinstance(map_stmt, sx.MapStmt) and [r.glyphs for r in map_stmt.rows] == [".#", ".."]


def test_spans_are_one_based_and_end_exclusive() -> None:
    stmt = only_statement("start  home vertical\n")
    assert isinstance(stmt, sx.StartStmt) and isinstance(stmt.where, sx.Name)
    span = stmt.where.span
    assert (span.line, span.column, span.end_line, span.end_column) == (1, 8, 1, 12)


@pytest.mark.parametrize("name, extra", [
    ("paper_case", set()),  # the authors' map: no region or `only` rule needed
    ("corridor_shaft", {"RegionStmt", "OnlyStmt"}),
])
def test_the_paper_cases_parse(repo_root: object, name: str, extra: set[str]) -> None:
    with open(f"specs/{name}.swarm", encoding="utf-8") as handle:
        text = handle.read()
    kinds = {type(s).__name__ for s in tree(text).statements}
    assert kinds == {"MissionStmt", "WorkspaceStmt", "MapStmt", "LegendStmt", "BlockStmt",
                     "FormationStmt", "InputStmt", "StartStmt", "ClauseStmt"} | extra


# --- syntax errors -------------------------------------------------------------------

def errors(text: str) -> list[tuple[str, str, int, int]]:
    result = parse(text, "t.swarm")
    assert result.tree is None
    return [(d.code, d.message, d.span.line, d.span.column) for d in result.diagnostics]


def test_missing_formation_after_start() -> None:
    assert errors("start home\n") == [("E004", "expected a formation name", 1, 11)]
    assert errors("start (0,0)\n") == [("E004", "expected a formation name", 1, 12)]


def test_unclosed_parenthesis_points_at_the_opening_one() -> None:
    result = parse("guarantee always ((a | b) & c\n", "t.swarm")
    (diag,) = result.diagnostics
    assert diag.code == "E008" and "unclosed parenthesis" in diag.message
    assert diag.notes[0].span is not None and diag.notes[0].span.column == 18


def test_unknown_statement_suggests_a_keyword() -> None:
    (diag,) = parse("strat home line\n", "t.swarm").diagnostics
    assert (diag.code, diag.message, diag.suggestion) == ("E007", "unknown statement 'strat'",
                                                          "did you mean 'start'?")


@pytest.mark.parametrize("text, message", [
    ("mission\n", "expected the mission's name"),
    ("workspace 5 x\n", "expected the number of rows"),
    ("workspace 5 x 5\n", "expected 'cell' and the cell size"),
    ("start\n", "expected where the swarm starts: a region name or a cell (c, r)"),
    ("only a\n", "expected ',' and another formation, or 'in' and a region"),
    ("only a in\n", "expected a region name"),
    ("formation f =\n", "expected an offset (x, y)"),
    ("region r = rect (0,0)\n", "expected '..' and the opposite corner"),
    ("region r =\n", "expected a region"),
    ("input i :\n", "expected the input's type: 'bool' or a set of values {a, b, ...}"),
    ("input i : bool =\n", "expected the initial value"),
    ("guarantee always\n", "expected a formula"),
    ("guarantee a ->\n", "expected a formula"),
    ("guarantee a b\n", "expected an operator or the end of the formula, found 'b'"),
    ("guarantee mode ==\n", "expected a value of the input"),
    ("define d\n", "expected '=' and a formula"),
])
def test_labelled_syntax_errors(text: str, message: str) -> None:
    assert errors(text)[0][1] == message


def test_known_mistakes_have_hints() -> None:
    (eq,) = parse("guarantee always (mode = a)\n", "t.swarm").diagnostics
    assert eq.suggestion == "to compare an input with a value write '=='"
    (amp,) = parse("guarantee a && b\n", "t.swarm").diagnostics
    assert amp.suggestion == "write a single '&' (or 'and')"
    (close,) = parse("guarantee a)\n", "t.swarm").diagnostics
    assert close.message == "unexpected ')': there is no '(' to close"


def test_unclosed_blocks() -> None:
    (diag,) = parse("map\n . .\nlegend\n H = home\nend\n", "t.swarm").diagnostics
    assert (diag.code, diag.message, diag.span.line) == ("E003", "the map block is not closed",
                                                         1)
    (eof,) = parse("swarm\n  robots 3\n", "t.swarm").diagnostics
    assert eof.code == "E003" and eof.notes[0].span is not None and eof.notes[0].span.line == 1


def test_several_syntax_errors_in_one_run() -> None:
    text = "mission\nstart home\nguarantee (a\nworkspace 5 x 5 cell 1\nfoo\n"
    assert [(code, line) for code, _, line, _ in errors(text)] == [
        ("E004", 1), ("E004", 2), ("E008", 3), ("E007", 5)]


def test_error_labels_are_consistent() -> None:
    """Each example in the label table stops with a syntax error, and no parser state has two
    different labels."""
    from lark.exceptions import UnexpectedToken

    from swarmspec.frontend.parser.grammar import lark_parser
    from swarmspec.frontend.parser.messages import LABELS
    seen: dict[object, str] = {}
    for what, _, examples in LABELS:
        for example in examples:
            with pytest.raises(UnexpectedToken) as caught:
                lark_parser().parse(example)
            state = caught.value.state.position
            assert seen.setdefault(state, what) == what, example


def test_keywords_are_read_off_the_grammar() -> None:
    """Statement and block keywords come from grammars/swarm.lark: each statement's first
    word, in the grammar's order; blocks are the statements closed by `end`."""
    from swarmspec.frontend.parser import grammar

    assert grammar.STATEMENT_KEYWORDS == (
        "mission", "workspace", "map", "legend", "region", "swarm", "formation", "only",
        "input", "define", "start", "assume", "guarantee", "control")
    assert grammar.BLOCK_KEYWORDS == ("map", "legend", "swarm", "control")
    assert (grammar.MAP_KEYWORD, grammar.END_KEYWORD) == ("map", "end")
    assert {"x", "cell", "in", "always", "G", "true"} <= grammar.KEYWORDS
    for keyword in grammar.STATEMENT_KEYWORDS:
        # Each starts a statement: the line is a bad statement, not an unknown one.
        (diag,) = parse(f"{keyword} ?\n", "t.swarm").diagnostics
        assert diag.code != "E007", keyword


def test_keywords_end_where_words_end() -> None:
    (stmt,) = parse("starthome line\n", "t.swarm").diagnostics
    assert (stmt.code, stmt.message) == ("E007", "unknown statement 'starthome'")
    (only,) = parse("only line inhome\n", "t.swarm").diagnostics
    assert only.message == "unexpected 'inhome'"
    assert [type(s) for s in tree("workspace 5x5 cell 1\n").statements] == [sx.WorkspaceStmt]
    # Keyword-like prefixes are fine inside names.
    assert formula("always (alwaysx & notready -> next nextstep)") == (
        "always", ("->", ("and", "alwaysx", "notready"), ("next", "nextstep")))


# --- issue 12: limits checked before parsing --------------------------------------------------

def test_an_operator_chain_too_long_is_refused_before_parsing() -> None:
    import time

    start = time.perf_counter()
    (diag,) = parse("guarantee always " + " & ".join(["home"] * 10_000) + "\n", "t").diagnostics
    assert time.perf_counter() - start < 1.0  # the parser never sees the 20,000 tokens
    assert diag.code == "E005" and diag.message == (
        "expression (each operator counts as a level) nested more than 100 levels deep")
    # a long chain across parentheses is shallow: only one group's chain counts
    shallow = " | ".join(f"(a{k} & b{k})" for k in range(60))
    assert parse(f"guarantee always {shallow}\n", "t").tree is not None


def test_too_many_tokens_is_one_error_before_parsing() -> None:
    from swarmspec.limits import MAX_TOKENS

    text = "guarantee always !obstacle | home\n" * (MAX_TOKENS // 6 + 1)
    (diag,) = parse(text, "t").diagnostics
    assert diag.code == "E011"
    # map rows do not count: a 1,000 x 1,000 map is one token
    assert parse("map\n" + ("." * 1000 + "\n") * 1000 + "end\n", "t").tree is not None


@pytest.mark.slow  # parses files at the size limits
def test_comment_lines_cost_nothing_and_stay_glyphs_in_a_map() -> None:
    text = "# note\n" * 200_000 + "mission m\nmap\n# # .\nend\n"
    result = parse(text, "t")
    assert result.tree is not None
    (mission, mp) = result.tree.statements
    assert mission.span.line == 200_001 and isinstance(mp, sx.MapStmt)
    assert mp.rows[0].glyphs == "##."


# --- the operator table (`formula.OPERATORS`) is the grammar's --------------------------------

GrammarOperator = tuple[int, fm.Fixity, int | None]
"""An operator spelling as the grammar reads it: its level in the chain of formula rules, its
fixity and (prefix operators) the level of its operand."""


def grammar_operators(lark: Lark) -> tuple[list[str], dict[str, GrammarOperator], set[str]]:
    """The formula rules of a grammar, read off its Lark parser: the chain of levels
    (`?formula: iff`, `?iff: implies | ...`, ..., loosest first, each level's rule having one
    alternative that is the next level alone), each operator spelling, and every other string
    in those rules (parentheses, comparisons, constants)."""
    strings = {t.name: str(t.pattern.value) for t in lark.terminals if t.pattern.type == "str"}
    rules: dict[str, list[tuple[str, ...]]] = {}
    for rule in lark.rules:
        rules.setdefault(rule.origin.name, []).append(tuple(s.name for s in rule.expansion))
    chain = ["formula"]
    while below := [alt[0] for alt in rules[chain[-1]] if len(alt) == 1 and alt[0] in rules]:
        (level,) = below
        assert level not in chain, f"the formula rules loop at {level}"
        chain.append(level)
    operators: dict[str, GrammarOperator] = {}
    others: set[str] = set()
    for index, rule_name in enumerate(chain):
        tighter = chain[index + 1] if index + 1 < len(chain) else None
        for alt in rules[rule_name]:
            if alt == (tighter,):
                continue
            if len(alt) == 3 and alt[1] in strings and alt[0] in rules and alt[2] in rules:
                fixity = {(rule_name, tighter): fm.Fixity.LEFT,
                          (tighter, rule_name): fm.Fixity.RIGHT}[(alt[0], alt[2])]
                operators[strings[alt[1]]] = (index, fixity, None)
            elif len(alt) == 2 and alt[0] in strings and alt[1] in rules:
                operators[strings[alt[0]]] = (index, fm.Fixity.PREFIX, chain.index(alt[1]))
            else:
                others.update(strings[s] for s in alt if s in strings)
    return chain, operators, others


def operator_table_problems(lark: Lark) -> list[str]:
    """How `formula.OPERATORS` (and its comparisons and constants) differ from the grammar."""
    chain, operators, others = grammar_operators(lark)
    table = {spelling: op for op in fm.OPERATORS for spelling in op.spellings}
    problems = [f"'{s}' is in the grammar, not in the table" for s in operators.keys() - table]
    problems += [f"'{s}' is in the table, not in the grammar" for s in table.keys() - operators]
    if len(table) != sum(len(op.spellings) for op in fm.OPERATORS):
        problems.append("a spelling is in the table twice")
    # Precedences by rank: the table's distinct levels, a whole formula's first, a leaf's last.
    levels = sorted({fm.FORMULA, fm.PRIMARY, *(op.precedence for op in fm.OPERATORS)})
    if len(levels) != len(chain):
        problems.append(f"the grammar has {len(chain)} levels ({', '.join(chain)}), "
                        f"the table {len(levels)}")
    for spelling in operators.keys() & table.keys():
        op = table[spelling]
        operand = levels.index(op.operand_precedence) if op.arity == 1 else None
        if operators[spelling] != (levels.index(op.precedence), op.fixity, operand):
            problems.append(f"'{spelling}': the grammar reads {operators[spelling]}, the table "
                            f"{(levels.index(op.precedence), op.fixity, operand)}")
    if others != {"(", ")", *fm.COMPARISONS, *fm.CONSTANTS.values()}:
        problems.append(f"other strings in the formula rules: {sorted(others)}")
    return problems


def test_the_operator_table_is_the_grammars() -> None:
    """grammars/swarm.lark, as the parser loads it, spells and ranks each operator as the table
    the printer and the nesting scan read (`formula.OPERATORS`)."""
    from swarmspec.frontend.parser.grammar import lark_parser

    assert operator_table_problems(lark_parser()) == []


@pytest.mark.parametrize("old, new", [
    ('("next" | "X")', '("next" | "X" | "N")'),
    ('| ("always" | "[]" | "G")', '| ("always" | "G")'),
    ('"!" | "not"', '"!" | "not" | "~"'),
    ('?implies: or_ | or_ "->" implies', '?implies: or_ | implies "->" or_'),
    ('?or_: and_ | or_ ("|" | "or") and_ -> or_\n?and_: unary | and_ ("&" | "and") unary',
     '?or_: and_ | or_ ("&" | "and") and_ -> or_\n?and_: unary | and_ ("|" | "or") unary'),
    ('NAME (EQ | NE) NAME', 'NAME (EQ | NE | LT) NAME'),
], ids=["alias-added", "alias-dropped", "symbol-added", "associativity", "precedence",
        "comparison-added"])
def test_the_table_check_sees_a_grammar_change(old: str, new: str) -> None:
    from swarmspec.frontend.parser.grammar import grammar_text

    text = grammar_text()
    assert old in text
    changed = text.replace(old, new) + ('\nLT: "<"\n' if "LT" in new else "")
    assert operator_table_problems(Lark(changed, parser="lalr")) != []


@pytest.mark.parametrize("op", fm.OPERATORS, ids=lambda op: op.node.__name__)
def test_every_spelling_builds_the_tables_node(op: fm.Operator) -> None:
    for spelling in op.spellings:
        stmt = only_statement(f"guarantee {spelling} a\n" if op.arity == 1 else
                              f"guarantee a {spelling} b\n")
        assert isinstance(stmt, sx.ClauseStmt) and type(stmt.formula) is op.node, spelling
        written = fm.to_text(stmt.formula)  # in the canonical spelling
        assert written.replace(" ", "") == (f"{op.canonical}a" if op.arity == 1 else
                                            f"a{op.canonical}b")


# --- E005: one check, whatever the spelling -------------------------------------------------

E005_EXPRESSION = (
    "E005", "expression (each operator counts as a level) nested more than 100 levels deep",
    "split the formula into `define` statements")
PREFIX_SPELLINGS = [s for op in fm.OPERATORS if op.fixity is fm.Fixity.PREFIX
                    for s in op.spellings]
BINARY_SPELLINGS = [s for op in fm.OPERATORS if op.arity == 2 for s in op.spellings]


@pytest.mark.parametrize("spelling", PREFIX_SPELLINGS)
def test_deep_prefix_operators_are_one_e005_in_any_spelling(spelling: str) -> None:
    """3,000 nested `next` and 3,000 nested `X` (`always` and `G`...) are refused before
    parsing, with the same message, at the 100th of them (`always` is the first level)."""
    from swarmspec.frontend.parser.recovery import paren_depth_errors

    text = "guarantee always " + f"{spelling} " * 3000 + "home\n"
    (diag,) = parse(text, "t").diagnostics
    assert (diag.code, diag.message, diag.suggestion) == E005_EXPRESSION
    assert diag.span.column == len("guarantee always ") + 99 * (len(spelling) + 1) + 1
    assert paren_depth_errors(text, "t") == [diag]  # found by the scan, not the parse tree


@pytest.mark.parametrize("spelling", BINARY_SPELLINGS)
def test_long_operator_chains_are_one_e005_in_any_spelling(spelling: str) -> None:
    from swarmspec.frontend.parser.recovery import paren_depth_errors

    text = "guarantee always " + f" {spelling} ".join(["home"] * 3000) + "\n"
    (diag,) = parse(text, "t").diagnostics
    assert (diag.code, diag.message, diag.suggestion) == E005_EXPRESSION
    assert paren_depth_errors(text, "t") == [diag]


def test_the_parse_tree_check_says_the_same() -> None:
    """`a & always a & always a ...` nests two levels per `&` and slips past the scan (one per
    `&`): the parse tree's check reports it, in the same words."""
    from swarmspec.frontend.parser.recovery import paren_depth_errors

    text = "guarantee always a" + " & always a" * 60 + "\n"
    assert paren_depth_errors(text, "t") == []
    (diag,) = parse(text, "t").diagnostics
    assert (diag.code, diag.message, diag.suggestion) == E005_EXPRESSION
