"""Diagnostics: rendering, JSON, the code registry, golden files and docs/diagnostics.md.

Golden files: tests/golden/diagnostics/CODE_what.swarm holds a wrong mission and
CODE_what.expected the exact rendered diagnostics for it, with the path relative to the
repository root. After a reviewed change of messages, regenerate them (and the examples in
docs/diagnostics.md) with `pytest tests/test_diagnostics.py --update-goldens`
(or SWARMSPEC_UPDATE_GOLDENS=1).
"""

from __future__ import annotations

import contextlib
import io
import json
import re
from pathlib import Path

import pytest
from goldens import assert_golden

from swarmspec.cli import main
from swarmspec.diagnostics import (
    CODES,
    Diagnostic,
    Note,
    Severity,
    Span,
    error,
    info,
    render,
    render_all,
    render_json,
    sorted_unique,
    summary,
    warning,
)
from swarmspec.frontend import load_text
from swarmspec.limits import MAX_FILE_BYTES
from swarmspec.pipeline import check_assumptions, lint_file
from swarmspec.source import SourceFile

ROOT = Path(__file__).resolve().parent.parent
GOLDEN = ROOT / "tests" / "golden" / "diagnostics"
DOCS = ROOT / "docs" / "diagnostics.md"
GOLDEN_FILES = sorted(p.name for p in GOLDEN.glob("*.swarm"))
# E009: a file that large is refused before it is read (exit code 2); E000: a bug.
NOT_FROM_A_FILE = {"E000", "E009"}


# --- rendering ----------------------------------------------------------------------------

def test_render_like_rustc() -> None:
    source = SourceFile("m.swarm", "mission m\nstart gaol vertical\n")
    d = error("E203", "unknown region 'gaol'", Span("m.swarm", 2, 7, 2, 11),
              notes=[Note("regions are declared in the legend", Span.point("m.swarm", 1, 1)),
                     Note("a note without a place")],
              suggestion="did you mean 'goal'?")
    assert render(d, source) == "\n".join([
        "m.swarm:2:7: error[E203]: unknown region 'gaol'",
        "  |",
        "2 | start gaol vertical",
        "  |       ^^^^",
        "  = note: m.swarm:1:1: regions are declared in the legend",
        "  = note: a note without a place",
        "  = help: did you mean 'goal'?",
    ])


def test_render_without_source_and_wide_gutter() -> None:
    d = warning("W701", "region 'r' is declared but never used", Span("m.swarm", 120, 8, 120, 9))
    assert render(d) == "m.swarm:120:8: warning[W701]: region 'r' is declared but never used"
    source = SourceFile("m.swarm", "\n" * 119 + "region r = cells (0,0)\n")
    assert render(d, source).split("\n")[1:] == ["    |", "120 | region r = cells (0,0)",
                                                 "    |        ^"]


def test_render_multiline_span_marks_to_the_end_of_the_first_line() -> None:
    source = SourceFile("m.swarm", "map\n . .\nend\n")
    d = error("E302", "x", Span("m.swarm", 1, 1, 3, 4))
    assert render(d, source).split("\n")[3] == "  | ^^^"


def test_render_tabs_and_long_lines() -> None:
    source = SourceFile("m.swarm", "\tstart x y\n" + "a" * 500 + "B\n")
    d = error("E001", "x", Span("m.swarm", 1, 8, 1, 9))
    assert render(d, source).split("\n")[2:4] == ["1 |  start x y", "  |        ^"]
    long = error("E001", "x", Span("m.swarm", 2, 501, 2, 502))
    shown, caret = render(long, source).split("\n")[2:4]
    assert shown[4 + caret.index("^") - 4] == "B"


def test_render_lines_split_like_the_parser() -> None:
    # A form feed is whitespace to the parser, not a line break.
    source = SourceFile("m.swarm", "a\x0cb\nstart x\r\n")
    assert source.line(2) == "start x"
    assert source.line(1) == "a\x0cb"


def test_json_one_object_per_line_with_stable_keys() -> None:
    ds = [error("E001", "bad", Span("m", 1, 2, 1, 3), notes=[Note("n", Span.point("m", 1, 1))]),
          info("I701", "vacuous", Span("m", 2, 1, 2, 5))]
    lines = render_json(ds).split("\n")
    assert len(lines) == 2
    first = json.loads(lines[0])
    assert first == {"code": "E001", "message": "bad", "severity": "error",
                     "span": {"file": "m", "line": 1, "column": 2, "end_line": 1,
                              "end_column": 3},
                     "notes": [{"message": "n", "span": {"file": "m", "line": 1, "column": 1,
                                                         "end_line": 1, "end_column": 2}}],
                     "suggestion": None}
    assert lines[0].index('"code"') < lines[0].index('"message"') < lines[0].index('"notes"')


def test_sorted_unique_and_summary() -> None:
    a = error("E001", "a", Span("m", 2, 1, 2, 2))
    b = warning("W701", "b", Span("m", 1, 5, 1, 6))
    assert sorted_unique([a, b, a]) == [b, a]
    assert summary([a, b, a]) == "2 errors, 1 warning"
    assert summary([]) == "0 errors, 0 warnings"
    assert Diagnostic(Severity.INFO, "I701", "x", a.span).is_error is False


# --- the code registry ------------------------------------------------------------------------

def codes_in_source() -> set[str]:
    found: set[str] = set()
    for path in (ROOT / "swarmspec").rglob("*.py"):
        if path == ROOT / "swarmspec" / "diagnostics.py":  # the registry itself
            continue
        found |= set(re.findall(r'"([EWI][0-9]{3})"', path.read_text("utf-8")))
    return found


def test_every_code_used_is_registered() -> None:
    assert codes_in_source() - set(CODES) == set()


def test_every_registered_code_is_used() -> None:
    assert set(CODES) - codes_in_source() == set()


def test_every_code_has_a_golden_file() -> None:
    covered = {name[:4] for name in GOLDEN_FILES}
    assert set(CODES) - NOT_FROM_A_FILE - covered == set()


def test_every_code_is_documented() -> None:
    text = DOCS.read_text("utf-8")
    for code in CODES:
        assert f"### {code}" in text, code


# --- golden files ----------------------------------------------------------------------------

def rendered(name: str) -> str:
    """What `swarmspec lint` reports: lint, and the assumption checks that solve games."""
    result = check_assumptions(lint_file(f"tests/golden/diagnostics/{name}"))
    return render_all(result.diagnostics, result.source) + "\n"


@pytest.mark.slow  # every golden diagnostic, with the games
@pytest.mark.parametrize("name", GOLDEN_FILES)
def test_golden(name: str, repo_root: Path, update_goldens: bool) -> None:
    actual = rendered(name)
    expected_path = GOLDEN / name.replace(".swarm", ".expected")
    assert_golden(expected_path, actual, update_goldens, "diagnostics")
    code = name[:4]
    assert f"[{code}]" in actual, f"{name} does not produce {code}"


# --- docs/diagnostics.md ------------------------------------------------------------------------

BEGIN, END = "<!-- BEGIN GENERATED: codes -->", "<!-- END GENERATED: codes -->"


def cli_output(path: str) -> str:
    """What `swarmspec lint PATH` prints (standard error, then standard output)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        main(["lint", path])
    return err.getvalue() + out.getvalue()


def generated_docs() -> str:
    parts = [BEGIN, ""]
    by_code: dict[str, list[str]] = {}
    for name in GOLDEN_FILES:
        by_code.setdefault(name[:4], []).append(name)
    for code, description in CODES.items():
        kind = {"E": "error", "W": "warning", "I": "info"}[code[0]]
        parts += [f"### {code}", "", f"*{kind}* — {description}.", ""]
        for name in by_code.get(code, []):
            path = f"tests/golden/diagnostics/{name}"
            parts += [f"Example: `{path}`", "", "```text", f"$ swarmspec lint {path}",
                      cli_output(path).rstrip("\n"), "```", ""]
        if code == "E000":
            parts += ["Reported instead of a traceback if the front end itself fails; the "
                      "fuzz tests check that no input produces it.", ""]
        if code == "E009":
            text = "#" * (MAX_FILE_BYTES + 1)
            result = load_text(text, "<text>")
            parts += ["Only text handed to `swarmspec.frontend.load_text` can reach this: "
                      "`swarmspec lint` refuses a file that large before reading it, with exit "
                      "code 2. Output of `load_text('#' * (MAX_FILE_BYTES + 1), '<text>')`:",
                      "", "```text", render_all(result.diagnostics), "```", ""]
    parts.append(END)
    return "\n".join(parts)


@pytest.mark.slow  # every golden diagnostic, with the games
def test_docs_examples_are_the_real_output(repo_root: Path, update_goldens: bool) -> None:
    text = DOCS.read_text("utf-8")
    assert BEGIN in text and END in text
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    fresh = head + generated_docs() + tail
    if update_goldens and text != fresh:
        DOCS.write_text(fresh, encoding="utf-8")
        text = fresh
    assert text == fresh, "docs/diagnostics.md is stale: run pytest --update-goldens"
