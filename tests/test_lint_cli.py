"""`swarmspec lint` through `swarmspec.cli.main`: output and exit codes 0 / 1 / 2."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from swarmspec.cli import main

GOOD = """\
mission m
workspace 3 x 2 cell 1.0
map
  . . H
  . # .
end
legend
  H = home
end
swarm
  robots 3
end
formation line = (-0.35, 0) (0, 0) (0.35, 0)
start home line
guarantee always eventually home
guarantee always eventually !home
"""


def write(tmp_path: Path, name: str, content: str | bytes) -> str:
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8")
    return str(path)


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["lint", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_clean_file_exits_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, "good.swarm", GOOD)
    code, out, err = run(capsys, path)
    assert code == 0 and out == f"{path}: ok (0 errors, 0 warnings)\n" and err == ""


def test_warnings_still_exit_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, "warn.swarm", GOOD + "region spare = cells (0,0)\n")
    code, out, err = run(capsys, path)
    assert code == 0
    assert "warning[W701]: region 'spare' is declared but never used" in err
    assert "ok (0 errors, 1 warning)" in out


def test_errors_exit_1_and_are_all_reported(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    text = GOOD.replace("start home line", "start hme line") + "guarantee always eventually gaol\n"
    path = write(tmp_path, "bad.swarm", text)
    code, _, err = run(capsys, path)
    assert code == 1
    assert f"{path}:14:7: error[E203]: unknown region 'hme'" in err
    assert f"{path}:17:29: error[E205]: unknown name 'gaol'" in err
    assert err.rstrip().endswith(f"{path}: 2 errors, 0 warnings")


def test_several_syntax_errors_in_one_run(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    text = GOOD.replace("start home line", "start home") + "guarantee always (home\nfoo bar\n"
    code, _, err = run(capsys, write(tmp_path, "syntax.swarm", text))
    assert code == 1
    assert err.count("error[") == 3
    assert "expected a formation name" in err and "unclosed parenthesis" in err
    assert "unknown statement 'foo'" in err


def test_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = str(tmp_path / "nope.swarm")
    code, out, err = run(capsys, path)
    assert (code, out, err) == (2, "", f"error: {path}: no such file\n")


def test_directory_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, str(tmp_path))
    assert code == 2 and "is a directory" in err


def test_unreadable_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, "locked.swarm", GOOD)

    def denied(*args: object) -> int:
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(os, "open", denied)  # source.py opens files with os.open
    code, _, err = run(capsys, path)
    assert (code, err) == (2, f"error: {path}: permission denied\n")


def test_not_utf8_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, "latin1.swarm", "mission m\n# caf\xe9\n".encode("latin-1"))
    code, _, err = run(capsys, path)
    assert code == 2
    assert err == (f"error: {path}:2: the file is not UTF-8 text (byte 0xe9 at offset 15); "
                   "save it as UTF-8\n")


def test_binary_garbage_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, "garbage.swarm", bytes(range(256)) * 4)
    code, _, err = run(capsys, path)
    assert code == 2 and "not UTF-8" in err


def test_nul_bytes_are_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, write(tmp_path, "nul.swarm", b"mission m\n\x00\x01\x02\n"))
    assert code == 1 and "error[E006]" in err


def test_too_large_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, "huge.swarm", b"# padding\n" * (1024 * 1024))  # 10 MB
    code, _, err = run(capsys, path)
    assert code == 2
    assert err == (f"error: {path}: the file is 10.0 MB (10,485,760 bytes); the limit for a "
                   "mission is 4.0 MB (4,194,304 bytes)\n")


def test_empty_file_is_an_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(capsys, write(tmp_path, "empty.swarm", ""))
    assert code == 1 and "error[E010]: the file is empty" in err


def test_worst_exit_code_of_several_files(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    good = write(tmp_path, "good.swarm", GOOD)
    bad = write(tmp_path, "bad.swarm", GOOD.replace("robots 3", "robots 2"))
    assert run(capsys, good, bad)[0] == 1
    assert run(capsys, good, str(tmp_path / "missing.swarm"), bad)[0] == 2


def test_json_format(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """One document (its shape: tests/test_cli_json.py), the diagnostics in position order."""
    text = GOOD.replace("start home line", "start hme line").replace("robots 3", "robots 3\n"
                                                                                "  radius 0.2")
    path = write(tmp_path, "bad.swarm", text)
    code, out, err = run(capsys, "--format", "json", path)
    assert code == 1 and err == ""
    (entry,) = json.loads(out)["files"]
    assert entry["file"] == path and entry["status"] == "errors"
    assert entry["summary"] == {"error": 1, "warning": 1, "info": 0}
    objects = entry["diagnostics"]
    assert [o["code"] for o in objects] == ["W401", "E203"]  # sorted by position
    first = objects[1]
    assert list(first) == ["code", "message", "notes", "severity", "span", "suggestion"]
    assert first["span"] == {"file": path, "line": 15, "column": 7, "end_line": 15,
                             "end_column": 10}
    assert first["severity"] == "error" and first["suggestion"] == "did you mean 'home'?"
    # Stable: the same bytes on a second run.
    assert run(capsys, "--format", "json", path)[1] == out


def test_json_clean_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "--format", "json", write(tmp_path, "good.swarm", GOOD))
    document = json.loads(out)
    assert code == 0 and document["ok"] is True
    assert [(f["status"], f["diagnostics"]) for f in document["files"]] == [("ok", [])]


def test_directory_stands_for_its_missions(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    write(tmp_path, "b.swarm", GOOD)
    (tmp_path / "sub").mkdir()
    write(tmp_path / "sub", "a.swarm", GOOD)
    code, out, _ = run(capsys, str(tmp_path))
    assert code == 0
    assert out.splitlines() == [f"{tmp_path}/b.swarm: ok (0 errors, 0 warnings)",
                                f"{tmp_path}/sub/a.swarm: ok (0 errors, 0 warnings)"]


def test_stdin(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    import io
    import sys

    bad = GOOD.replace("start home line", "start hme line")
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(bad.encode("utf-8"))))
    code, _, err = run(capsys, "--stdin-filename", "mine.swarm", "-")
    assert code == 1 and "mine.swarm:14:7: error[E203]: unknown region 'hme'" in err


def test_internal_error_is_a_diagnostic_not_a_traceback(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    import swarmspec.frontend

    def broken(*args: object) -> object:
        raise ValueError("boom")

    monkeypatch.setattr(swarmspec.frontend, "resolve", broken)
    code, _, err = run(capsys, write(tmp_path, "good.swarm", GOOD))
    assert code == 1 and "error[E000]: internal error in the front end: ValueError: boom" in err


def test_verbose_lint_says_which_gr1_class_each_clause_is(
        repo_root: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["lint", "-v", "specs/paper_case.swarm"]) == 0
    out = capsys.readouterr().out
    assert "line 54: assume (safety): always (!battery & home -> next battery)" in out
    assert "line 58: guarantee (liveness): always eventually (goal & triangle)" in out


# --- one robot numbering (issue 26) ------------------------------------------------------

NUMBERED = """\
mission numbered
workspace 4 x 3 cell 1.0
map
  . . . .
  . . # .
  . H . .
end
legend
  H = home
end
swarm
  robots 3
  radius 0.2
  separation 0.3
end
formation line = (-0.35, 0) (0, 0) (0.35, 0)
start home line
guarantee always eventually home
"""


def test_robot_numbering_agrees_everywhere(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """Robot i is the i-th offset counting from 0, row i of the positions: lint, explain,
    the controller's errors, the monitor and the plots all say so (the monitor's and the
    plots' own tests check their side with the same rule)."""
    import numpy as np

    from swarmspec.codegen import render
    from swarmspec.frontend import load_text
    from swarmspec.simulation.simulate import import_file
    from swarmspec.synthesis import synthesize
    from swarmspec.viz.plots import robot_handles

    # lint: offsets 1 and 2 are 0.05 m apart
    tight = NUMBERED.replace("(0, 0) (0.35, 0)", "(0.3, 0) (0.35, 0)")
    assert main(["lint", write(tmp_path, "tight.swarm", tight)]) == 1
    assert "robots 1 and 2 are 0.05 m apart" in capsys.readouterr().err
    # explain: at (1,1) only offset 2 (x + 0.35, radius 0.2) reaches obstacle cell (2,1)
    path = write(tmp_path, "numbered.swarm", NUMBERED)
    assert main(["explain", path, "--state", "(1,1) line"]) == 0
    assert "robot 2's disc at (1.85, 1.50) overlaps obstacle cell (2,1)" in \
        capsys.readouterr().out
    # the controller: row 2 of the positions inside that obstacle cell
    mission = load_text(NUMBERED, "numbered.swarm").mission
    assert mission is not None
    strategy = synthesize(mission).strategy
    assert strategy is not None
    module = tmp_path / "numbered_ctl.py"
    module.write_text(render.render_module(mission, strategy, module_name="numbered_ctl",
                                           source_file="numbered.swarm"), "utf-8")
    ctl = import_file(module).Controller()
    x = np.array(ctl.start_positions())
    x[2] = (2.5, 1.5)  # the centroid stays in the start cell (1,0)
    with pytest.raises(ValueError, match=r"robot 2 at \(2\.500, 1\.500\)"):
        ctl.reset(x, {})
    assert [h.get_label() for h in robot_handles(3)] == ["robot 0", "robot 1", "robot 2"]


def test_quiet_leaves_out_infos_not_warnings(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 26: the README's own `always !obstacle` gave five I701 lines on every run."""
    path = write(tmp_path, "m.swarm", GOOD + "guarantee always !obstacle\n")
    code, out, err = run(capsys, path)
    assert code == 0 and "info[I701]" in err
    code, out, err = run(capsys, "--quiet", path)
    assert code == 0 and "I701" not in err and out == f"{path}: ok (0 errors, 0 warnings)\n"
