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

from swarmspec.diagnostics import Diagnostic, Span, render_all, render_json
from swarmspec.frontend import FrontEndResult, SourceError, load, load_text
from swarmspec.mission import Mission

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
