"""Fuzzing the front end: whatever the input, the outcome is a Mission or a list of
diagnostics with valid spans, never an exception.

Inputs: random text, random bytes (through a real file), random token soup, mutated
versions of every specs/*.swarm file (globbed: new example missions are picked up), specs
with edge numbers or absurd nesting, and grammar-built missions with hostile numbers through
the abstraction's lint (and, with sane numbers, through synthesis). The generators are in
fuzz_inputs.py, shared with the 100,000-input campaign `benchmarks/fuzz.py`. About 3,300
examples in all; the whole file runs in about a minute.
"""

from __future__ import annotations

import random
import tempfile
from pathlib import Path

import fuzz_inputs
import pytest
from fuzz_inputs import SPEC_TEXTS, SPECS, TOKENS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from swarmspec import formula as fm
from swarmspec import pipeline
from swarmspec.diagnostics import Diagnostic, Span, render_all, render_json
from swarmspec.frontend import FrontEndResult, SourceError, load, load_text
from swarmspec.mission import Mission
from swarmspec.source import SourceFile

pytestmark = pytest.mark.slow  # fuzzing: thousands of generated missions

FUZZ = settings(max_examples=600, deadline=None, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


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


@settings(FUZZ, max_examples=900)
@given(st.randoms(use_true_random=False))
def test_mutated_specs(rng: random.Random) -> None:
    analyse(fuzz_inputs.mutated_spec(rng))


@settings(FUZZ, max_examples=200)
@given(st.randoms(use_true_random=False))
def test_edge_numbers_and_deep_nesting(rng: random.Random) -> None:
    analyse(fuzz_inputs.edge_numbers(rng))
    analyse(fuzz_inputs.deep_nesting(rng))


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


LISTED = {"doubling defines, 25 levels": "E214", "cell 1e-300": "E309", "cell 1e300": "E309",
          "offsets 1e300": "E410", "offsets 1e5": "E410", "polygon_sides 1000000": "E404",
          "robots 1000": "E404", "9 bool inputs": None, "12 bool inputs": None,
          "enum of 10,000 values": "E215", "robots \uff13": "E001",
          "reserved enum value": "E202", "syntax error and a semantic one": "E205",
          "comment in a map row": "E301", "start region holding an obstacle": None}


def test_every_case_the_issue_lists_answers_with_its_diagnostic() -> None:
    """Issue 12's list, through the front end and the abstraction's lint (several used to hang
    or end in E000). The 2 s target is measured by benchmarks/fuzz.py; the bound here only
    catches a hang, on a machine as loaded as CI's."""
    import time

    cases = fuzz_inputs.listed_cases()
    assert set(cases) == set(LISTED)
    for name, text in cases.items():
        start = time.perf_counter()
        checked = lint_whole(text)
        assert time.perf_counter() - start < 20.0, name
        found = {d.code for d in checked.diagnostics if d.is_error}
        expected = LISTED[name]
        assert (expected in found) if expected else checked.ok, (name, found)


# --- grammar-based: whole missions, every number drawn from the edges of its range ----------

def lint_whole(text: str) -> pipeline.Checked:

    checked = pipeline.lint_source(SourceFile("f.swarm", text))
    for d in checked.diagnostics:
        assert d.code != "E000", d.message
    return checked


@settings(FUZZ, max_examples=250)
@given(st.randoms(use_true_random=False))
def test_grammar_missions_with_edge_numbers(rng: random.Random) -> None:
    """Front end and the abstraction's lint (the DFTS is built), never an internal error;
    whatever lints clean is within every limit the language promises."""
    from swarmspec.limits import MAX_EXPANDED_SIZE, MAX_FORMATION_EXTENT, MAX_GAME_STATES

    text = fuzz_inputs.grammar_mission(rng)
    checked = lint_whole(text)
    analyse(text)  # spans and rendering, as for every other fuzzed text
    m = checked.mission
    if m is None:
        return
    assert m.grid.columns * m.grid.rows * len(m.formations) <= MAX_GAME_STATES
    for f in m.formations:
        assert all(max(abs(x), abs(y)) + m.params.radius <= MAX_FORMATION_EXTENT *
                   m.grid.cell_size for x, y in f.offsets)
    m.params.validate()
    assert all(sum(1 for _ in fm.walk(c.body)) <= MAX_EXPANDED_SIZE for c in m.guarantees)


@settings(FUZZ, max_examples=12)
@given(st.randoms(use_true_random=False))
def test_grammar_missions_synthesize_without_a_traceback(rng: random.Random) -> None:
    """`check` on what lints clean: a verdict, never an exception."""
    checked = lint_whole(fuzz_inputs.grammar_mission(rng, sane=True))
    if checked.mission is not None:
        result = pipeline.synthesize(checked)
        assert result.realizable == (result.strategy is not None)
