"""Fuzzing the front end: whatever the input, the outcome is a Mission or a list of
diagnostics with valid spans, never an exception.

Inputs: random text, random bytes (through a real file), random token soup, and mutated
versions of every specs/*.swarm file (globbed: new example missions are picked up).
About 2,400 examples in all; the whole file runs in well under a minute.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmspec import formula as fm
from swarmspec import pipeline
from swarmspec.diagnostics import Diagnostic, Span, render_all, render_json
from swarmspec.frontend import FrontEndResult, SourceError, load, load_text
from swarmspec.mission import Mission
from swarmspec.source import SourceFile

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").glob("*.swarm"))
SPEC_TEXTS = [p.read_text("utf-8") for p in SPECS]

FUZZ = settings(max_examples=600, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

TOKENS = [
    "mission", "workspace", "x", "cell", "map", "end", "legend", "region", "cells", "rect",
    "swarm", "formation", "only", "in", "input", "bool", "define", "start", "assume",
    "guarantee", "control", "robots", "radius", "separation", "mu", "settle_time",
    "always", "eventually", "next", "X", "G", "F", "[]", "<>", "!", "not", "&", "and", "|",
    "or", "->", "<->", "==", "!=", "=", "(", ")", "{", "}", ",", ":", "..", "#", ".", "true",
    "false", "home", "goal", "obstacle", "line", "battery", "class", "None", "__import__",
    "0", "1", "-0.35", "1e999", "3", "0.5", "H", "G", "\n", "\n", "\n", " ", " ", "\t", "\r\n",
]


def check_span(span: Span, lines: list[str], name: str) -> None:
    assert span.file == name
    assert 1 <= span.line <= len(lines), (span, len(lines))
    assert 1 <= span.column <= len(lines[span.line - 1]) + 1, (span, lines[span.line - 1])
    assert 1 <= span.end_line <= len(lines), span
    # A point just after the last character (a missing token) ends one further.
    assert 1 <= span.end_column <= len(lines[span.end_line - 1]) + 2, span
    assert (span.end_line, span.end_column) >= (span.line, span.column), span


def check(text: str, result: FrontEndResult, name: str) -> None:
    lines = [line.removesuffix("\r") for line in text.split("\n")]
    assert isinstance(result.diagnostics, tuple)
    for d in result.diagnostics:
        assert isinstance(d, Diagnostic)
        assert d.code[0] in "EWI" and len(d.code) == 4
        assert d.code != "E000", d.message  # an internal error: a bug
        check_span(d.span, lines, name)
        for note in d.notes:
            if note.span is not None:
                check_span(note.span, lines, name)
    if result.mission is not None:
        assert isinstance(result.mission, Mission)
        assert not any(d.is_error for d in result.diagnostics)
    else:
        assert any(d.is_error for d in result.diagnostics)
    # Rendering never fails either.
    render_all(result.diagnostics, result.source)
    render_json(result.diagnostics)


def analyse(text: str) -> None:
    check(text, load_text(text, "f.swarm"), "f.swarm")


@FUZZ
@given(st.text(max_size=400))
def test_random_text(text: str) -> None:
    analyse(text)


@FUZZ
@given(st.lists(st.sampled_from(TOKENS), max_size=80).map(" ".join))
def test_token_soup(text: str) -> None:
    analyse(text)


_TMP = Path(tempfile.mkdtemp(prefix="swarmspec-fuzz-"))


@settings(FUZZ, max_examples=300)
@given(st.binary(max_size=400))
def test_random_bytes_through_a_file(data: bytes) -> None:
    path = _TMP / "f.swarm"
    path.write_bytes(data)
    try:
        result = load(path)
    except SourceError as exc:
        assert str(exc).startswith(str(path))
        return
    check(result.source.text, result, str(path))


@st.composite
def mutated_spec(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(SPEC_TEXTS))
    for _ in range(draw(st.integers(1, 4))):
        op = draw(st.sampled_from(["delete", "insert", "replace", "duplicate_line",
                                   "drop_line", "swap_lines"]))
        n = len(text)
        at = draw(st.integers(0, n))
        if op == "delete":
            text = text[:at] + text[at + draw(st.integers(1, 30)):]
        elif op in ("insert", "replace"):
            payload = draw(st.one_of(st.sampled_from(TOKENS), st.text(max_size=5)))
            cut = at + (len(payload) if op == "replace" else 0)
            text = text[:at] + payload + text[cut:]
        else:
            lines = text.split("\n")
            k = draw(st.integers(0, len(lines) - 1))
            if op == "duplicate_line":
                lines.insert(k, lines[k])
            elif op == "drop_line":
                del lines[k]
            else:
                j = draw(st.integers(0, len(lines) - 1))
                lines[k], lines[j] = lines[j], lines[k]
            text = "\n".join(lines)
    return text


@settings(FUZZ, max_examples=900)
@given(mutated_spec())
def test_mutated_specs(text: str) -> None:
    analyse(text)


def test_every_spec_is_valid() -> None:
    assert SPECS, "no specs/*.swarm found"
    for path, text in zip(SPECS, SPEC_TEXTS, strict=True):
        result = load_text(text, path.name)
        check(text, result, path.name)
        assert result.mission is not None, path.name


# --- the hostile inputs named in the issue, once each ---------------------------------------

def test_hostile_inputs() -> None:
    base = SPEC_TEXTS[0] if SPEC_TEXTS else ""
    cases = [
        "",
        "\n\n\n",
        "\ufeff",
        "\x00\x01\x02binary\xff",
        "guarantee " + "(" * 10_000 + "home" + ")" * 10_000 + "\n",
        "guarantee " + "!" * 10_000 + "home\n",
        "region r = " + "!" * 10_000 + "home\n",
        "guarantee always " + " & ".join(["a"] * 5_000) + "\n",
        "guarantee " + "(" * 10_000 + "\n",
        base.replace("mu 1.5", "mu 1e999"),
        base.replace("robots 3", "robots 1e999"),
        base.replace("workspace 5 x 5", "workspace 1e999 x 5"),
        base.replace("workspace 5 x 5", "workspace 100000 x 100000"),
        base + "region class = cells (0,0)\nregion None = class\nregion __import__ = None\n"
               "guarantee always !__import__\n",
        "map\n" + "#" * 100_000 + "\n",
        "\r" * 100 + "mission m\r",
        "mission m\x0cworkspace\u2028 3 x 3 cell 1\n",
    ]
    for text in cases:
        analyse(text)


# --- grammar-based: whole missions, every number drawn from the edges of its range ----------

EDGE_NUMBERS = ["0", "-0", "-1", "1e-300", "1e300", "1e999", "-1e999", "0.001", "0.0009",
                "1000", "1000.0001", "3", "0.5", ".5", "5.", "256", "257", "100", "101", "1e5",
                "3600", "3600.1", "0.1", "0.09", "1e6", "1e6.5", "4294967296"]


def number(sane: st.SearchStrategy[float]) -> st.SearchStrategy[str]:
    """Mostly a sane value, sometimes an edge or any float at all."""
    return st.one_of(sane.map(lambda x: f"{x:.3g}"), st.sampled_from(EDGE_NUMBERS),
                     st.floats(allow_nan=False, allow_infinity=False).map(repr))


@st.composite
def grammar_mission(draw: st.DrawFn, sane: bool = False) -> str:
    """A mission that follows the grammar, statement by statement, with hostile numbers
    (`sane`: numbers a mission would really use, so that most of them lint clean)."""
    def num(lo: float, hi: float) -> str:
        value = st.floats(lo, hi)
        return draw(value.map(lambda x: f"{x:.3g}") if sane else number(value))

    columns, rows = draw(st.integers(1, 7)), draw(st.integers(1, 5))
    grid = [[draw(st.sampled_from(".....#")) for _ in range(columns)] for _ in range(rows)]
    grid[-1][0], grid[0][-1] = "H", "G"
    robots = draw(st.integers(1, 3))
    lines = ["mission fuzz", f"workspace {columns} x {rows} cell {num(0.8, 3)}", "map",
             *("  " + " ".join(row) for row in grid), "end",
             "legend", "  H = home", "  G = goal" if (columns, rows) != (1, 1) else "", "end",
             "swarm", f"  robots {robots if sane else draw(st.sampled_from([robots, 0, 1000]))}",
             f"  radius {num(0.01, 0.05)}", f"  separation {num(0.15, 0.3)}",
             f"  max_speed {num(1, 6)}", "end"]
    for k in range(draw(st.integers(1, 3))):
        # sane: a line of robots 0.32 m apart (separation <= 0.3), turned by k x 90 degrees
        line = [(0.32 * (i - (robots - 1) / 2), 0.0) for i in range(robots)]
        offsets = " ".join(f"({x:.3g}, {y:.3g})" if k % 2 == 0 else f"({y:.3g}, {x:.3g})"
                           for x, y in line) if sane else \
            " ".join(f"({num(-0.3, 0.3)}, {num(-0.3, 0.3)})" for _ in range(robots))
        lines.append(f"formation f{k} = {offsets}")
    inputs = draw(st.lists(st.integers(1, 6), max_size=4 if sane else 11))
    for k, size in enumerate(inputs):
        lines.append(f"input i{k} : bool" if size <= 2 else
                     f"input i{k} : {{{', '.join(f'v{j}' for j in range(size))}}}")
    depth = draw(st.integers(0, 11 if sane else 16))
    lines += ["define d0 = goal",
              *(f"define d{k} = d{k - 1} & d{k - 1}" for k in range(1, depth + 1))]
    lines += ["start home f0", f"guarantee always eventually d{depth}",
              "guarantee always !obstacle", "control"]
    for key in draw(st.lists(st.sampled_from(["settle_time", "mu", "goal_tolerance",
                                              "formation_tolerance", "polygon_sides",
                                              "slack_weight", "max_barrier_rate"]),
                             unique=True, max_size=4)):
        sane_value = {"settle_time": (2, 6), "mu": (1.2, 3), "polygon_sides": (8, 24),
                      "slack_weight": (0, 20), "max_barrier_rate": (5, 30)}.get(key, (0.05, 0.2))
        value = num(*sane_value)
        lines.append(f"  {key} {round(float(value)) if key == 'polygon_sides' and sane else value}")
    lines.append("end")
    return "\n".join(lines) + "\n"


def lint_whole(text: str) -> pipeline.Checked:

    checked = pipeline.lint_source(SourceFile("f.swarm", text))
    for d in checked.diagnostics:
        assert d.code != "E000", d.message
    return checked


@settings(FUZZ, max_examples=250)
@given(grammar_mission())
def test_grammar_missions_with_edge_numbers(text: str) -> None:
    """Front end and the abstraction's lint (the DFTS is built), never an internal error;
    whatever lints clean is within every limit the language promises."""
    from swarmspec.limits import MAX_EXPANDED_SIZE, MAX_FORMATION_EXTENT, MAX_GAME_POSITIONS

    checked = lint_whole(text)
    analyse(text)  # spans and rendering, as for every other fuzzed text
    m = checked.mission
    if m is None:
        return
    valuations = 1
    for i in m.inputs:
        valuations *= len(i.domain)
    assert m.grid.columns * m.grid.rows * len(m.formations) * valuations ** 2 <= \
        MAX_GAME_POSITIONS
    for f in m.formations:
        assert all(max(abs(x), abs(y)) + m.params.radius <= MAX_FORMATION_EXTENT *
                   m.grid.cell_size for x, y in f.offsets)
    m.params.validate()
    assert all(sum(1 for _ in fm.walk(c.body)) <= MAX_EXPANDED_SIZE for c in m.guarantees)


@settings(FUZZ, max_examples=12)
@given(grammar_mission(sane=True))
def test_grammar_missions_synthesize_without_a_traceback(text: str) -> None:
    """`check` on what lints clean: a verdict, never an exception."""
    checked = lint_whole(text)
    if checked.mission is not None:
        result = pipeline.synthesize(checked)
        assert result.realizable == (result.strategy is not None)
