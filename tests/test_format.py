"""The formatter (`swarmspec fmt`): canonical layout, comments kept, meaning kept, idempotent.

Meaning is checked with the front end itself: the formatted text must resolve to the same
`Mission` as the original, spans aside (`missions.layout_free`), or, for a mission with
errors, to the same diagnostics.
"""

from __future__ import annotations

import random
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from missions import layout_free, random_mission_text, relayout

from swarmspec.frontend import load_text
from swarmspec.frontend.formatter import Formatted, format_text
from swarmspec.frontend.tokens import lex

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").rglob("*.swarm"))
GOLDENS = sorted((ROOT / "tests" / "golden" / "diagnostics").glob("*.swarm"))


def formatted(text: str, name: str = "m.swarm") -> str:
    result = format_text(text, name)
    assert result.text is not None, [d.message for d in result.diagnostics]
    return result.text


def same_meaning(a: str, b: str) -> None:
    """`a` and `b` resolve to the same mission (spans aside), or to the same diagnostics."""
    first, second = load_text(a, "m.swarm"), load_text(b, "m.swarm")
    assert [(d.code, d.severity) for d in first.diagnostics] == \
           [(d.code, d.severity) for d in second.diagnostics]
    assert layout_free(first.mission) == layout_free(second.mission)


def comments(text: str) -> list[str]:
    lexed = lex(text)
    assert lexed is not None
    return [c.text for c in lexed.comments]


# --- the shipped missions -----------------------------------------------------------------

@pytest.mark.parametrize("path", SPECS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_spec_is_formatted(path: Path) -> None:
    """What `fmt --check specs/` checks in CI, without the command line."""
    text = path.read_text(encoding="utf-8")
    assert formatted(text) == text, f"run `swarmspec fmt {path.relative_to(ROOT)}`"


@pytest.mark.slow  # formats every spec and golden
@pytest.mark.parametrize("path", SPECS + GOLDENS, ids=lambda p: p.name)
def test_idempotent_and_meaning_preserving(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    result = format_text(text, "m.swarm")
    if result.text is None:  # a golden with a syntax error: refused, with the parser's errors
        assert [d.code for d in result.diagnostics] == \
               [d.code for d in load_text(text, "m.swarm").diagnostics]
        return
    assert formatted(result.text) == result.text
    same_meaning(text, result.text)
    assert comments(result.text) == comments(text)


# --- the layout ---------------------------------------------------------------------------

def test_canonical_layout() -> None:
    messy = "\n".join([
        "",
        "mission   m",
        "workspace 3x2   cell 1.0",
        "map   # top row first",
        "..H",
        "  . #  .",
        "",
        "end  # the map",
        "legend",
        "",
        "H=home",
        "hh   =  wide",
        "end",
        "",
        "",
        "region   a = cells(0,0)   ( 1 , 0 )",
        "# about b",
        "region bb=rect (0,0)..(1,1)|!a",
        "swarm",
        "robots 3   # three",
        "  radius 0.05",
        "",
        "end",
        "formation line=( -0.35 ,0)(0,0) (0.35,0)",
        "input mode:{ idle ,busy }=idle",
        "only line,line in a",
        "start(2,1)line",
        "define d = mode==idle and!a",
        "guarantee []<>(d|home)",
        "guarantee always( ! a -> next  !bb )",
        "assume G F mode != busy",
        "",
        "",
    ])
    assert formatted(messy) == "\n".join([
        "mission m",
        "workspace 3 x 2 cell 1.0",
        "map  # top row first",
        "  . . H",
        "  . # .",
        "end  # the map",
        "legend",
        "  H  = home",
        "  hh = wide",
        "end",
        "",
        "region a  = cells (0,0) (1,0)",
        "# about b",
        "region bb = rect (0,0) .. (1,1) | !a",
        "swarm",
        "  robots 3  # three",
        "  radius 0.05",
        "end",
        "formation line = (-0.35, 0) (0, 0) (0.35, 0)",
        "input mode : {idle, busy} = idle",
        "only line, line in a",
        "start (2,1) line",
        "define d = mode == idle and !a",
        "guarantee []<>(d | home)",
        "guarantee always (!a -> next !bb)",
        "assume G F mode != busy",
        "",
    ])


def test_comments_after_code_align_per_paragraph() -> None:
    text = formatted("\n".join([
        "swarm",
        "  robots 3 # r",
        "  radius 0.05",
        "  separation 0.3    # d_O",
        "end",
        "",
        "start home line # far away",
        "",
    ]))
    assert text.split("\n")[:7] == [
        "swarm",
        "  robots 3        # r",
        "  radius 0.05",
        "  separation 0.3  # d_O",
        "end",
        "",
        "start home line  # far away",
    ]


def test_windows_line_ends_are_kept() -> None:
    assert formatted("mission  m\r\nstart home  line\r\n") == "mission m\r\nstart home line\r\n"


def test_a_file_without_a_final_line_end_gets_one() -> None:
    assert formatted("mission m") == "mission m\n"


def test_syntax_errors_are_refused_with_the_parsers_diagnostics() -> None:
    result = format_text("mission m\nstart home\nguarantee always (a &\n", "bad.swarm")
    assert isinstance(result, Formatted) and result.text is None and not result.changed
    assert [d.code for d in result.diagnostics] == \
           [d.code for d in load_text("mission m\nstart home\nguarantee always (a &\n",
                                      "bad.swarm").diagnostics]
    assert all(d.span.file == "bad.swarm" for d in result.diagnostics)


# --- generated missions -------------------------------------------------------------------

@pytest.mark.slow  # formats every spec and golden
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 5000), noise=st.randoms(use_true_random=False))
def test_layout_noise_formats_back_to_the_canonical_text(seed: int, noise: random.Random) -> None:
    """Spaces, tabs and map packing do not matter: the formatted text is the same."""
    clean = random_mission_text(seed)
    messy = relayout(clean, noise)
    same_meaning(clean, messy)  # the noise itself changes nothing
    assert formatted(messy) == formatted(clean)


@pytest.mark.slow  # formats every spec and golden
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 5000), noise=st.randoms(use_true_random=False))
def test_generated_missions_keep_meaning_and_comments(seed: int, noise: random.Random) -> None:
    messy = relayout(random_mission_text(seed), noise, comments=True)
    text = formatted(messy)
    assert formatted(text) == text
    same_meaning(messy, text)
    assert comments(text) == comments(messy)


# --- the command line ---------------------------------------------------------------------

def test_fmt_check_passes_on_the_shipped_specs(repo_root: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    from swarmspec.cli import main

    assert main(["fmt", "--check", "specs/"]) == 0
    assert capsys.readouterr().err == f"0 files would be reformatted, {len(SPECS)} files " \
                                      "already formatted\n"


def test_fmt_rewrites_in_place_keeping_mode_and_byte_order_mark(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from swarmspec.cli import main

    path = tmp_path / "m.swarm"
    path.write_bytes(b"\xef\xbb\xbfmission   m  # name\n")
    path.chmod(0o640)
    assert main(["fmt", "--check", str(path)]) == 1
    assert f"would reformat {path}" in capsys.readouterr().err
    assert main(["fmt", str(path)]) == 0
    assert path.read_bytes() == b"\xef\xbb\xbfmission m  # name\n"
    assert path.stat().st_mode & 0o777 == 0o640
    assert f"reformatted {path}" in capsys.readouterr().err
    assert main(["fmt", "--check", str(path)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["m.swarm"]  # no temporary file left


def test_fmt_leaves_a_file_with_syntax_errors_alone(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    from swarmspec.cli import main

    path = tmp_path / "m.swarm"
    path.write_text("mission   m\nguarantee always (a &\n")
    assert main(["fmt", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:2:" in err and "error[E" in err and "not formatted" in err
    assert path.read_text() == "mission   m\nguarantee always (a &\n"


def test_fmt_stdin_prints_the_formatted_text(capsys: pytest.CaptureFixture[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    import io
    import sys

    from swarmspec.cli import main

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"mission   m\n")))
    assert main(["fmt", "-"]) == 0
    assert capsys.readouterr() == ("mission m\n", "")


def test_fmt_check_one_line_per_refused_file_and_counted(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]
                                                          ) -> None:
    """Issue 26: `fmt --check` printed every error of the files it refused, and its summary
    left them out."""
    from swarmspec.cli import main

    root = Path(__file__).resolve().parent.parent
    good = (root / "specs" / "paper_case.swarm").read_text("utf-8")
    (tmp_path / "good.swarm").write_text(good, "utf-8")
    (tmp_path / "bad.swarm").write_text("mission m\nguarantee always (a &\nstart hme x\n"
                                        "formation = \n", "utf-8")
    assert main(["fmt", "--check", str(tmp_path)]) == 1
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 2, lines
    assert lines[0].startswith(f"{tmp_path}/bad.swarm:2:") and "not formatted" in lines[0]
    assert "swarmspec lint" in lines[0]
    assert lines[1] == "0 files would be reformatted, 1 file already formatted, " \
                       "1 could not be formatted"
