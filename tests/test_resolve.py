"""The resolver: the Mission it builds, and every semantic check (with its code)."""

from __future__ import annotations

import re

import pytest
from missions import SMALL_MAP

from swarmspec import formula as fm
from swarmspec.diagnostics import Diagnostic, Severity
from swarmspec.frontend import load_text
from swarmspec.frontend.resolve import CONTROL_PARAMS, MAX_DEFINE_DEPTH, SWARM_PARAMS, classify
from swarmspec.mission import ClauseKind, Mission, QpParams

BASE = SMALL_MAP + """\
swarm
  robots 3
end
formation line = (-0.35, 0) (0, 0) (0.35, 0)
formation column = (0, -0.35) (0, 0) (0, 0.35)
input battery : bool = true
start home line
guarantee always eventually goal & column
assume always eventually battery
"""


def mission(text: str = BASE) -> Mission:
    result = load_text(text, "t.swarm")
    assert [d for d in result.diagnostics if d.is_error] == []
    assert result.mission is not None
    return result.mission


def diagnostics(text: str) -> list[Diagnostic]:
    return list(load_text(text, "t.swarm").diagnostics)


def codes(text: str) -> list[str]:
    return [d.code for d in diagnostics(text)]


def one(text: str, code: str) -> Diagnostic:
    found = [d for d in diagnostics(text) if d.code == code]
    assert len(found) == 1, [(d.code, d.message) for d in diagnostics(text)]
    return found[0]


# A solver other than the default (the list belongs to the QP back end and may change).
SOLVER = CONTROL_PARAMS["solver"].choices[-1]


def add(*lines: str) -> str:
    return BASE + "\n".join(lines) + "\n"


# --- the Mission ----------------------------------------------------------------------

def test_base_mission_is_clean() -> None:
    assert diagnostics(BASE) == []


def test_grid_and_map_orientation() -> None:
    m = mission()
    assert (m.grid.columns, m.grid.rows, m.grid.cell_size) == (4, 3, 1.0)
    # The top text row is the highest r.
    assert m.grid.obstacles == frozenset({(1, 1), (2, 1)})
    assert m.region("home").cells == frozenset({(0, 0)})
    assert m.region("goal").cells == frozenset({(3, 2)})
    assert m.region("obstacle").cells == m.grid.obstacles


def test_map_glyph_spaces_are_optional() -> None:
    packed = BASE.replace(". . . G", "...G").replace(". # # .", ".##.").replace(". . .\nend",
                                                                              "...\nend")
    assert mission(packed).grid == mission().grid


def test_region_forms() -> None:
    m = mission(add("region a = cells (0,0) (1,0)",
                    "region b = rect (3,2) .. (2,0)",  # corners in any order
                    "region c = a | b",
                    "region d = b & !obstacle",
                    "region e = not (a | b | home)",
                    "region f = g",                    # forward reference
                    "region g = rect (0,2) .. (0,2)",
                    "guarantee always !(a & b & c & d & e & f)"))
    assert m.region("a").cells == {(0, 0), (1, 0)}
    assert m.region("b").cells == {(2, 0), (3, 0), (2, 1), (3, 1), (2, 2), (3, 2)}
    assert m.region("c").cells == m.region("a").cells | m.region("b").cells
    assert m.region("d").cells == m.region("b").cells - {(2, 1)}
    all_cells = {(c, r) for c in range(4) for r in range(3)}
    assert m.region("e").cells == all_cells - m.region("c").cells
    assert m.region("f").cells == {(0, 2)}


def test_swarm_and_control_defaults() -> None:
    m = mission()
    assert m.params == QpParams(robots=3)
    assert set(SWARM_PARAMS) == {"robots", "radius", "separation", "max_speed", "dynamics",
                                 "control_period", "velocity_lag", "position_noise",
                                 "max_accel"}
    assert set(CONTROL_PARAMS) >= {"settle_time", "mu", "goal_tolerance",
                                   "formation_tolerance", "slack_weight"}


def test_swarm_and_control_keys() -> None:
    m = mission(BASE.replace("  robots 3\n", "  robots 3\n  radius 0.1\n  separation 0.3\n"
                                             "  max_speed 2\n  dynamics single_integrator\n")
                + "control\n  settle_time 3\n  mu 2\n  goal_tolerance 0.2\n"
                  f"  formation_tolerance 0.04\n  slack_weight 5\n  solver {SOLVER}\nend\n")
    assert (m.params.radius, m.params.separation, m.params.max_speed) == (0.1, 0.3, 2.0)
    c = m.params
    assert (c.settle_time, c.mu, c.goal_tolerance, c.formation_tolerance, c.slack_weight,
            c.solver) == (3.0, 2.0, 0.2, 0.04, 5.0, SOLVER)


def test_inputs() -> None:
    m = mission(add("input mode : {idle, search} = search", "input door : bool",
                    "input alarm : {off, on}",
                    "guarantee always (mode == search & door & alarm != on -> next home)"))
    assert m.input("battery").domain == (False, True) and m.input("battery").initial is True
    assert m.input("mode").domain == ("idle", "search") and m.input("mode").initial == "search"
    assert m.input("door").initial is None and m.input("alarm").initial is None


def test_start_forms() -> None:
    assert mission().start.cells == ((0, 0),)
    m = mission(BASE.replace("start home line", "start (3, 0) column"))
    assert (m.start.cells, m.start.formation) == (((3, 0),), "column")
    m = mission(add("region bottom = rect (0,0) .. (3,0)").replace(
        "start home line", "start bottom line").replace("goal & column", "goal & column & "
                                                                         "!bottom"))
    assert m.start.cells == ((0, 0), (1, 0), (2, 0), (3, 0))


def test_only_rules() -> None:
    m = mission(add("region lane = rect (1,0) .. (2,0)", "only line, column in lane",
                    "only line in home"))
    assert [(r.formations, r.region) for r in m.only] == [(("line", "column"), "lane"),
                                                          (("line",), "home")]


def test_clause_classes_and_atom_kinds() -> None:
    m = mission(add("define low = !battery",
                    "assume battery",
                    "assume always (low & home -> next battery)",
                    "guarantee always (low -> !goal)",
                    "guarantee G F home"))
    assert [c.kind for c in m.assumptions] == [ClauseKind.LIVENESS, ClauseKind.INIT,
                                               ClauseKind.SAFETY]
    assert [c.kind for c in m.guarantees] == [ClauseKind.LIVENESS, ClauseKind.SAFETY,
                                              ClauseKind.LIVENESS]
    safety = m.guarantees[1]
    assert safety.text == "always (low -> !goal)"
    # The define is expanded and every atom knows what it is.
    kinds = {(a.name, a.kind) for a in fm.atoms(safety.body) if isinstance(a, fm.Atom)}
    assert kinds == {("battery", "input"), ("goal", "region")}
    assert {(a.name, a.kind) for a in fm.atoms(m.guarantees[0].body)
            if isinstance(a, fm.Atom)} == {("goal", "region"), ("column", "formation")}


def test_python_keyword_and_dunder_names_resolve() -> None:
    m = mission(add("region class = cells (1,0)", "input None : bool", "define __import__ = None",
                    "formation def = (-0.35, 0) (0, 0) (0.35, 0)",
                    "guarantee always (class & __import__ -> next def)"))
    assert m.region("class").cells == {(1, 0)}
    assert m.input("None").is_bool


def test_classify_directly() -> None:
    span = mission().guarantees[0].span
    a = fm.Atom("p", span, "input")
    assert isinstance(classify(a, "assume", "p", span), type(mission().guarantees[0]))
    bad = classify(fm.Eventually(fm.Always(a, span), span), "guarantee", "", span)
    assert isinstance(bad, Diagnostic) and bad.code == "E601"


# --- diagnostics: statements and blocks ---------------------------------------------------

def test_missing_required_statements() -> None:
    text = "mission m\n"
    messages = {d.message for d in diagnostics(text) if d.code == "E101"}
    assert messages == {"the mission has no 'workspace' statement",
                        "the mission has no 'swarm' block", "the mission declares no formation",
                        "the mission has no 'start' statement"}


def test_second_statement_points_at_both() -> None:
    d = one(add("start (3,0) line"), "E102")
    assert d.span.line == 21 and d.notes[0].span is not None and d.notes[0].span.line == 18


def test_no_mission_name_warns() -> None:
    d = one(BASE.replace("mission m\n", ""), "W101")
    assert "named 't'" in d.message


@pytest.mark.parametrize("block, code", [
    ("swarm\n  robots 3\n  robot 2\nend", "E103"),
    ("swarm\n  robots 3\n  robots 2\nend", "E104"),
    ("swarm\n  robots three\nend", "E105"),
    ("swarm\n  robots 3\n  dynamics double\nend", "E105"),
])
def test_block_key_errors(block: str, code: str) -> None:
    assert code in codes(BASE.replace("swarm\n  robots 3\nend", block))


def test_unknown_key_did_you_mean() -> None:
    d = one(BASE + "control\n  settle 3\nend\n", "E103")
    assert d.suggestion == "did you mean 'settle_time'?"


# --- names ----------------------------------------------------------------------------------

def test_unknown_name_did_you_mean() -> None:
    d = one(add("guarantee always eventually gaol"), "E205")
    assert (d.message, d.suggestion) == ("unknown name 'gaol'", "did you mean 'goal'?")
    assert (d.span.line, d.span.column) == (21, 29)


def test_unknown_region_and_formation() -> None:
    assert one(BASE.replace("start home line", "start hom line"), "E203").suggestion == \
        "did you mean 'home'?"
    d = one(BASE.replace("start home line", "start home lines"), "E204")
    assert d.suggestion == "did you mean 'line'?"
    d = one(BASE.replace("start home line", "start home zzz"), "E204")
    assert d.suggestion == "the formations are: column, line"


def test_duplicate_name_points_at_both_places() -> None:
    d = one(add("region line = cells (0,0)"), "E201")
    assert d.message == "duplicate name 'line'" and d.span.line == 21
    assert d.notes[0].span is not None and d.notes[0].span.line == 15
    assert "formation" in d.notes[0].message
    assert "E201" in codes(add("input goal : bool"))
    assert "E201" in codes(add("region obstacle = cells (0,0)"))


def test_reserved_word_as_name() -> None:
    for word in ("always", "end", "true", "G", "cell"):
        assert "E202" in codes(add(f"region {word} = cells (0,0)")), word


def test_enum_value_not_in_domain() -> None:
    text = add("input mode : {idle, search}", "guarantee always (mode == serch -> home)")
    d = one(text, "E207")
    assert d.suggestion == "did you mean 'search'?" and d.span.column == 27


def test_bool_input_compared_to_a_value() -> None:
    d = one(add("guarantee always (battery == true -> home)"), "E208")
    assert d.suggestion == "write 'battery' or '!battery'"


def test_compare_non_input_and_enum_as_bool() -> None:
    assert "E209" in codes(add("guarantee always (home == a -> home)"))
    assert "E210" in codes(add("input mode : {a, b}", "guarantee always (mode -> home)"))


def test_self_reference() -> None:
    assert "E211" in codes(add("define a = b", "define b = a", "guarantee always a"))
    assert "E211" in codes(add("region r = s | home", "region s = r",
                               "guarantee always !r"))


def test_initial_value_errors() -> None:
    assert "E212" in codes(add("input mode : {a, b} = c"))
    assert "E212" in codes(add("input door : bool = open"))


def test_define_chain_too_deep() -> None:
    chain = [f"define d{k} = d{k + 1} | home" for k in range(MAX_DEFINE_DEPTH + 5)]
    text = add(*chain, f"define d{MAX_DEFINE_DEPTH + 5} = goal", "guarantee always d0")
    assert codes(text).count("E213") == 1


@pytest.mark.slow  # resolves missions at the size limits
def test_region_chain_too_deep() -> None:
    chain = [f"region r{k} = r{k + 1}" for k in range(2000)]
    text = add(*chain, "region r2000 = home", "guarantee always !r0")
    assert codes(text) == ["E213"]


def test_expanded_formula_too_deep() -> None:
    wide = " | ".join(["home"] * 90)
    # `a | home | ...` is left-nested: `a` sits at the bottom, so each define adds 90 levels.
    text = add(f"define a = {wide}", f"define b = a | {wide}", f"define c = b | {wide}",
               "guarantee always c")
    assert "E005" in codes(text)


def test_single_value_enum_warns() -> None:
    assert "W201" in codes(add("input mode : {only_one}", "guarantee always (mode == only_one "
                                                          "-> home)"))


# --- workspace, map, legend -------------------------------------------------------------------

def test_map_row_of_the_wrong_width() -> None:
    d = one(BASE.replace(". # # .", ". # # . ."), "E301")
    assert d.message == "map row has 5 cells but the workspace has 4 columns"
    assert d.span.line == 5


def test_map_with_the_wrong_number_of_rows() -> None:
    d = one(BASE.replace("  H . . .\n", "  H . . .\n  . . . .\n"), "E302")
    assert d.message == "the map has 4 rows but the workspace has 3"


def test_glyph_not_in_legend() -> None:
    d = one(BASE.replace(". . . G", ". . Z G"), "E303")
    assert d.message == "glyph 'Z' is not in the legend" and (d.span.line, d.span.column) == (4, 7)


def test_cell_outside_the_grid() -> None:
    d = one(add("region far = cells (4,0)", "guarantee always !far"), "E304")
    assert d.message == "cell (4, 0) is outside the 4 x 3 grid"
    assert "E304" in codes(add("region far = rect (0,0) .. (0,3)", "guarantee always !far"))
    assert "E304" in codes(add("region neg = cells (-1,0)", "guarantee always !neg"))


@pytest.mark.parametrize("workspace, code", [
    ("workspace 0 x 3 cell 1.0", "E305"),
    ("workspace 4 x 3 cell -1", "E305"),
    ("workspace 2000 x 1000 cell 1", "E306"),
    ("workspace 4.5 x 3 cell 1", "E406"),
    ("workspace 4 x 3 cell 1e999", "E405"),
])
def test_workspace_errors(workspace: str, code: str) -> None:
    assert code in codes(BASE.replace("workspace 4 x 3 cell 1.0", workspace))


def test_legend_errors() -> None:
    assert "E307" in codes(BASE.replace("  G = goal\n", "  G = goal\n  . = dot\n"))
    assert "E307" in codes(BASE.replace("  G = goal\n", "  G = goal\n  GG = dot\n"))
    assert "E308" in codes(BASE.replace("  G = goal\n", "  G = goal\n  G = other\n"))
    assert "W301" in codes(BASE.replace("  G = goal\n", "  G = goal\n  Q = unused\n"))


# --- swarm, formations, parameters ---------------------------------------------------------------

def test_formation_with_the_wrong_number_of_offsets() -> None:
    d = one(add("formation pair = (-0.2, 0) (0.2, 0)"), "E401")
    assert d.message == "formation 'pair' has 2 offsets but the swarm has 3 robots"
    assert d.notes[0].span is not None and d.notes[0].span.line == 13  # the `robots` line


def test_formation_closer_than_separation() -> None:
    d = one(add("formation tight = (-0.1, 0) (0, 0) (0.1, 0)"), "E402")
    assert d.message == ("in formation 'tight' robots 0 and 1 are 0.1 m apart, closer than the "
                         "separation 0.3 m")
    assert any("more pair" in n.message for n in d.notes)


def test_formation_not_centred_says_the_shift() -> None:
    d = one(add("formation off = (0, 0) (0.4, 0) (0.8, 0)"), "W402")
    assert d.message == "the offsets of formation 'off' are not centred: their mean is (0.4, 0)"
    assert "(-0.4, 0) m" in d.notes[0].message


def test_separation_less_than_two_radii_warns() -> None:
    text = BASE.replace("  robots 3\n", "  robots 3\n  radius 0.2\n")
    assert "W401" in codes(text)


@pytest.mark.parametrize("block, key", [
    ("control\n  mu 1\nend", "mu"),
    ("control\n  mu 0.5\nend", "mu"),
    ("control\n  settle_time 0\nend", "settle_time"),
    ("control\n  settle_time -2\nend", "settle_time"),
    ("control\n  goal_tolerance 0\nend", "goal_tolerance"),
    ("control\n  formation_tolerance -0.1\nend", "formation_tolerance"),
    ("control\n  slack_weight -1\nend", "slack_weight"),
    ("swarm\n  robots 0\nend", "robots"),
    ("swarm\n  robots 3\n  radius 0\nend", "radius"),
    ("swarm\n  robots 3\n  separation -1\nend", "separation"),
    ("swarm\n  robots 3\n  max_speed 0\nend", "max_speed"),
])
def test_parameters_out_of_range(block: str, key: str) -> None:
    text = BASE.replace("swarm\n  robots 3\nend", block) if block.startswith("swarm") \
        else BASE + block + "\n"
    d = one(text, "E404")
    assert d.message.startswith(f"'{key}' must be ")


def test_huge_number_is_an_error_not_a_crash() -> None:
    assert "E405" in codes(BASE + "control\n  mu 1e999\nend\n")
    assert "E405" in codes(add("formation big = (-1e999, 0) (0, 0) (1e999, 0)"))


# --- start and only ------------------------------------------------------------------------------

def test_start_on_an_obstacle() -> None:
    d = one(BASE.replace("start home line", "start (1,1) line"), "E501")
    assert d.message == "start cell (1, 1) is an obstacle"
    walls = one(add("region walls = cells (1,1) (2,1)").replace("start home line",
                                                                 "start walls line"), "E501")
    assert walls.message == "every cell of start region 'walls' is an obstacle"


def test_a_start_region_holding_obstacles_starts_in_its_free_cells() -> None:
    """Issue 12: docs/language.md promises regions may hold obstacles; `start` with one
    used to be E501."""
    m = mission(add("region mid = rect (0,1) .. (3,1)").replace("start home line",
                                                                "start mid line"))
    assert m.start.cells == ((0, 1), (3, 1))


def test_reserved_words_are_not_enum_values() -> None:
    d = one(add("input mode : {idle, always}"), "E202")
    assert d.message == "'always' is a reserved word and cannot be a value of input 'mode'"
    assert [x.code for x in diagnostics(add("input mode : {idle, always, next}"))] == ["E202"] * 2
    flag = one(add("input flag : {true, off}"), "E202")
    assert flag.suggestion == "for a yes/no signal declare 'input NAME : bool'"


def test_start_outside_the_grid() -> None:
    assert "E304" in codes(BASE.replace("start home line", "start (9,9) line"))


def test_start_region_without_cells() -> None:
    assert "E503" in codes(add("region none = home & goal").replace("start home line",
                                                                    "start none line"))


def test_only_naming_unknown_formation_or_region() -> None:
    assert "E204" in codes(add("only lines in home"))
    assert "E203" in codes(add("only line in hme"))
    assert "E203" in codes(add("only line in column"))  # a formation, not a region


def test_start_formation_forbidden_by_only() -> None:
    d = one(add("only column in home"), "E505")
    assert d.notes[0].span is not None and d.notes[0].span.line == 21


# --- GR(1) ---------------------------------------------------------------------------------------

@pytest.mark.parametrize("clause, code", [
    ("guarantee eventually always goal", "E601"),
    ("guarantee F G goal", "E601"),
    ("guarantee always next next goal", "E602"),
    ("guarantee always (home -> X X goal)", "E602"),
    ("assume always (battery -> next home)", "E603"),
    ("assume always (battery -> next line)", "E603"),
    ("guarantee always eventually next goal", "E604"),
    ("guarantee always eventually (goal & always home)", "E604"),
    ("guarantee always eventually goal & always eventually home", "E604"),
    ("guarantee eventually goal", "E605"),
    ("guarantee always (home -> eventually goal)", "E605"),
    ("guarantee home & always goal", "E605"),
    ("guarantee (always home) | (always goal)", "E605"),
    ("guarantee next goal", "E606"),
    ("guarantee home -> next goal", "E606"),
    ("guarantee always always goal", "E608"),
    ("guarantee always home & always goal", "E608"),
    ("assume home", "E609"),
])
def test_not_gr1(clause: str, code: str) -> None:
    d = one(add(clause), code)
    assert d.is_error
    assert any("GR(1) forms" in n.message for n in d.notes) or code == "E609"


def test_gr1_error_points_at_the_offending_operator() -> None:
    d = one(add("guarantee always (home -> eventually goal)"), "E605")
    assert (d.span.line, d.span.column) == (21, 27)


def test_next_on_inputs_in_assumptions_is_fine() -> None:
    m = mission(add("assume always (!battery & home -> next battery)"))
    assert m.assumptions[-1].kind is ClauseKind.SAFETY


def test_define_with_temporal_operator_is_classified_after_expansion() -> None:
    assert "E605" in codes(add("define later = eventually goal", "guarantee always (home -> "
                                                                "later)"))


# --- several errors, one run ----------------------------------------------------------------------

def test_all_semantic_errors_reported_in_one_run() -> None:
    text = add("region r = cells (9,9)", "formation pair = (0, 0) (1, 0)",
               "guarantee always eventually gaol", "assume home",
               "input mode : {a, b}", "guarantee always (mode == c -> home)")
    found = codes(text)
    for code in ("E304", "E401", "E205", "E609", "E207"):
        assert code in found
    assert all(d.severity in (Severity.ERROR, Severity.WARNING, Severity.INFO)
               for d in diagnostics(text))


# --- docs/language.md stays in step with the parameters -------------------------------------

def test_language_reference_lists_every_parameter_and_default() -> None:
    from pathlib import Path

    text = (Path(__file__).resolve().parent.parent / "docs" / "language.md").read_text("utf-8")
    rows = {line.split("|")[1].strip().strip("`"): line.split("|")
            for line in text.splitlines() if line.startswith("| `")}
    defaults = {**vars(QpParams(robots=1)), "robots": None, "dynamics": "single_integrator"}
    for key, param in {**SWARM_PARAMS, **CONTROL_PARAMS}.items():
        assert key in rows, key
        default = rows[key][3].strip()
        if key == "robots":
            assert "required" in default
        elif defaults[key] is None:  # an optional key, left out
            assert default == "none", key
        elif isinstance(defaults[key], str):
            assert default == f"`{defaults[key]}`"
            listed = set(re.findall(r"`([^`]+)`", rows[key][4]))
            assert listed == set(param.choices), key
        else:
            assert float(default.strip("`")) == defaults[key], key
            assert param.range_text() in rows[key][4], key  # the range lint enforces (E404)


def test_language_reference_lists_the_reserved_words() -> None:
    """The reserved words are derived from the grammar; docs/language.md lists them."""
    from pathlib import Path

    from swarmspec.frontend.resolve import RESERVED

    text = (Path(__file__).resolve().parent.parent / "docs" / "language.md").read_text("utf-8")
    found = re.search(r"\*\*Reserved words\*\* \(cannot be used as names\): `([^`]*)`", text)
    assert found is not None
    assert RESERVED == frozenset(found.group(1).split())
    assert "x" not in RESERVED  # contextual: a fine name


def test_unknown_glyph_reported_once_with_a_count() -> None:
    text = BASE.replace(". . . G", "Z Z . G").replace("H . . .", "H Z . .")
    d = one(text, "E303")
    assert (d.span.line, d.span.column) == (4, 3)
    assert d.notes[0].message == "'Z' is also used here (it appears 3 times)"


def test_a_million_cells_lint_quickly() -> None:
    import time

    rows = ["H" + " ." * 999] + ["." + " ." * 998 + " #"] * 998 + ["." + " ." * 998 + " G"]
    text = ("mission big\nworkspace 1000 x 1000 cell 1\nmap\n" + "\n".join(rows) + "\nend\n"
            "legend\n  H = home\n  G = goal\nend\nswarm\n  robots 3\nend\n"
            "formation line = (-0.35, 0) (0, 0) (0.35, 0)\nstart home line\n"
            "guarantee always eventually goal\n")
    start = time.perf_counter()
    m = mission(text)
    assert len(m.grid.obstacles) == 998 and m.region("goal").cells == {(999, 0)}
    assert time.perf_counter() - start < 5.0


def test_two_glyphs_one_region_and_a_byte_order_mark() -> None:
    text = "\ufeff" + BASE.replace("  G = goal\n", "  G = goal\n  K = goal\n").replace(
        "H . . .", "H . . K")
    assert mission(text).region("goal").cells == {(3, 2), (3, 0)}


# --- issue 12: the semantic checks run past a syntax error -----------------------------------

def test_a_syntax_error_does_not_hide_the_semantic_errors() -> None:
    """Reproduction: one syntax error used to hide every semantic error of the file."""
    text = BASE.replace("start home line", "start home line\nworkspace oops") \
        + "guarantee always eventually gaol\n"
    found = [(d.code, d.span.line) for d in diagnostics(text) if d.is_error]
    assert found == [("E001", 19), ("E205", 22)]
    assert load_text(text, "t.swarm").mission is None


def test_what_a_broken_statement_declares_is_not_reported_unknown() -> None:
    # The broken formation, region, input and legend entry would declare these names:
    # "unknown formation 'column'" etc. would only repeat the syntax errors.
    text = (BASE.replace("formation column = (0, -0.35) (0, 0) (0, 0.35)",
                         "formation column = (0, -0.35) (0, 0) (0, 0.35")
            .replace("  G = goal", "  G = goal goal")
            .replace("input battery : bool = true", "input battery : bool = maybe yes")
            + "region dock = cells (0,0\nformaton spare = (0, 0)\n"
              "guarantee always (dock | spare -> battery)\n")
    assert [d.code for d in diagnostics(text)] == ["E001", "E008", "E001", "E008", "E007"]


def test_a_broken_swarm_key_is_not_also_missing() -> None:
    text = BASE.replace("robots 3", "robots \uff13")
    (diag,) = diagnostics(text)
    assert diag.code == "E001" and diag.suggestion == "write '3'"
    assert "U+FF13 (FULLWIDTH DIGIT THREE)" in diag.notes[0].message


@pytest.mark.parametrize("gone", ["workspace 4 x 3 cell 1.0", "start home line",
                                  "mission m", "formation line = (-0.35, 0) (0, 0) (0.35, 0)"])
def test_a_broken_statement_is_not_also_missing(gone: str) -> None:
    broken = gone.replace(" ", " ?", 1)
    text = BASE.replace(gone, broken)
    if gone.startswith("formation"):
        text = text.replace("start home line", "start home column")
    assert [d.code for d in diagnostics(text)] == ["E001"]


def test_a_broken_block_is_not_also_missing() -> None:
    text = BASE.replace("swarm\n  robots 3\nend", "swarm ?\n  robots 3\nend")
    assert [d.code for d in diagnostics(text)] == ["E001"]
    text = BASE.replace("legend\n", "legend ?\n")
    assert [d.code for d in diagnostics(text)] == ["E001"]  # no E303 for H and G


def doubling_defines(levels: int) -> str:
    return add("define d0 = home", *(f"define d{k} = d{k - 1} & d{k - 1}"
                                     for k in range(1, levels + 1)),
               f"guarantee always eventually d{levels}")


@pytest.mark.slow  # resolves missions at the size limits
@pytest.mark.parametrize("levels", [13, 25, 2000])
def test_doubling_defines_are_refused_in_linear_time(levels: int) -> None:
    """Reproduction: 25 levels of `define dk = dk-1 & dk-1` (901 bytes) hung lint."""
    import time

    start = time.perf_counter()
    found = diagnostics(doubling_defines(levels))
    assert time.perf_counter() - start < 5.0
    # Where the excess starts (d13: 2 x 8,191 + 1 nodes) and the clause it makes too large.
    e214 = [d for d in found if d.code == "E214"]
    assert [d.message for d in e214][0] == ("with its defines expanded define 'd13' has more "
                                            "than 10,000 operators and atoms (the limit)")
    assert e214[0].notes[0].message == "'d12' alone expands to 8,191 operators and atoms"
    if levels > 13:
        assert len(e214) == 2 and e214[1].span.line == e214[0].span.line + levels - 12


def test_defines_under_the_expansion_limit_are_fine() -> None:
    assert mission(doubling_defines(12)).guarantees[-1].body is not None


@pytest.mark.slow  # resolves missions at the size limits
def test_a_plain_formula_over_the_expansion_limit() -> None:
    big = "(home & goal & battery)"  # 5 nodes; 2^11 copies under 2^11 - 1 '|': 12,287 nodes
    for _ in range(11):
        big = f"({big} | {big})"
    d = one(add(f"guarantee always {big}"), "E214")
    assert d.notes == ()


# --- issue 12: every number has a range -------------------------------------------------------

@pytest.mark.parametrize("old, new, code", [
    ("cell 1.0", "cell 1e-300", "E309"),      # hung in geometry.box_stencil
    ("cell 1.0", "cell 1e300", "E309"),       # 2,852 lines of CasADi debug output in check
    ("(-0.35, 0) (0, 0) (0.35, 0)", "(-1e300, 0) (0, 0) (1e300, 0)", "E410"),  # hung
    ("(-0.35, 0) (0, 0) (0.35, 0)", "(-1e5, 0) (0, 0) (1e5, 0)", "E410"),  # E000 MemoryError
    ("robots 3", "robots 1000", "E404"),      # passed lint, then check hung
    ("robots 3", "robots 3\n  radius 20", "E410"),
    ("robots 3", "robots 3\n  max_speed 1e9", "E404"),
    ("end\nformation", "end\ncontrol\n  polygon_sides 1000000\nend\nformation", "E404"),
    ("end\nformation", "end\ncontrol\n  settle_time 0.01\nend\nformation", "E404"),
])
def test_extreme_numbers_get_a_diagnostic(old: str, new: str, code: str) -> None:
    text = BASE.replace(old, new, 1)
    assert text != BASE
    assert code in codes(text)


def test_the_range_is_in_the_message() -> None:
    d = one(BASE.replace("end\nformation", "end\ncontrol\n  polygon_sides 1000000\nend\n"
                                           "formation", 1), "E404")
    assert d.message == "'polygon_sides' must be >= 3 and <= 256, not 1000000"


def test_a_formation_within_the_extent_is_fine() -> None:
    m = mission(BASE.replace("cell 1.0", "cell 0.05").replace("robots 3", "robots 3\n"
                                                               "  radius 0.01\n"
                                                               "  separation 0.02")
                + "control\n  goal_tolerance 0.01\n  formation_tolerance 0.01\nend\n")
    assert m.grid.cell_size == 0.05  # 0.35 m + 0.01 m = 7.2 cells: inside the 10 allowed


def test_an_input_with_too_many_values_is_refused_before_any_game() -> None:
    """10,000 values spent 6.4 s extracting the strategy, and the file limit allows 500,000."""
    values = ", ".join(f"v{k}" for k in range(10_000))
    d = one(add(f"input e : {{{values}}}"), "E215")
    assert d.message.startswith("input 'e' has 10,000 values, more than the 4,096")
    mission(add("input e : {" + ", ".join(f"v{k}" for k in range(4096)) + "}"))


def test_many_bool_inputs_are_no_longer_refused() -> None:
    """Synthesis keeps inputs symbolic: twelve bool inputs (a MemoryError traceback once,
    then E215 while the game listed valuations) are a small game."""
    mission(add("\n".join(f"input i{k} : bool" for k in range(12))))


def test_the_game_size_limit_is_on_abstract_states() -> None:
    from swarmspec.limits import MAX_GAME_STATES

    def grid(formations: int) -> str:
        return ("mission m\nworkspace 1024 x 1024 cell 1.0\nswarm\n  robots 3\nend\n" +
                "".join(f"formation f{k} = (-0.35, 0) (0, 0) (0.35, 0)\n"
                        for k in range(formations)) +
                "start (0,0) f0\nguarantee always eventually f1\n")

    assert 1024 * 1024 * 4 <= MAX_GAME_STATES < 1024 * 1024 * 5
    assert "E215" not in codes(grid(4))
    d = one(grid(5), "E215")
    assert "5,242,880 abstract states (1,048,576 free cells x 5 formations)" in d.message
    assert "GB and" in d.message and d.span.line == 2


def test_a_comment_in_a_map_row_is_explained_once() -> None:
    """Reproduction: a trailing comment in a map row gave 8 errors, none about comments."""
    (d,) = diagnostics(BASE.replace("  . # # .", "  . # # .   # the wall"))
    assert (d.code, d.span.column) == ("E301", 13)
    assert "cannot hold a comment" in d.message
    (line,) = diagnostics(BASE.replace("map\n", "map\n  # top row first\n"))
    assert line.code == "E301"


def test_a_formation_with_a_bad_offset_is_not_also_unknown() -> None:
    """Found by the grammar fuzzer: "'line' is a formation, not a formation"."""
    text = BASE.replace("formation line = (-0.35, 0)", "formation line = (-1e999, 0)")
    assert [d.code for d in diagnostics(text)] == ["E405"]


def test_a_grid_whose_cell_count_overflows_a_float() -> None:
    """Found by benchmarks/fuzz.py: `workspace 1e300 x 4294967296` was E000 (OverflowError)."""
    d = one(BASE.replace("workspace 4 x 3", "workspace 1e300 x 4294967296"), "E306")
    assert d.message == ("a 1e300 x 4294967296 grid has more than 10^309 cells; the limit is "
                         "1,048,576")
