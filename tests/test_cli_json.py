"""`--format json`: every command prints exactly one document on stdout, in every outcome,
with the shape of docs/cli-output.schema.json; `-` reads standard input."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path
from typing import Any

import jsonschema
import pytest

from swarmspec.cli import main

ROOT = Path(__file__).resolve().parent.parent
SCHEMA = json.loads((ROOT / "docs" / "cli-output.schema.json").read_text("utf-8"))
PAPER = "specs/paper_case.swarm"
BAD = "mission m\nworkspace 3 x 2 cell 1.0\nstart nowhere line\n"


def document(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any]]:
    """Run `swarmspec argv`; its exit code and the one JSON document it printed (validated)."""
    code = main(list(argv))
    out = capsys.readouterr().out
    assert out.endswith("\n") and out.count("\n") == 1, f"not one document on one line: {out!r}"
    doc = json.loads(out)
    jsonschema.validate(doc, SCHEMA)
    assert doc["exit_code"] == code and doc["ok"] is (code == 0)
    assert doc["command"] == (argv[0] if argv[0] in ("lint", "fmt", "check", "compile", "graph",
                                                     "monitor", "simulate", "lsp") else "")
    return code, doc


def stdin(monkeypatch: pytest.MonkeyPatch, data: bytes) -> None:
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(data)))


def statuses(doc: dict[str, Any]) -> list[str]:
    return [f["status"] for f in doc["files"]]


@pytest.fixture(autouse=True)
def _at_root(repo_root: Path) -> None:
    """Paths in the documents are relative to the repository root."""


# --- lint -------------------------------------------------------------------------------

def test_lint_ok_errors_and_refusals_in_one_document(tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.swarm"
    bad.write_text(BAD)
    binary = tmp_path / "binary.swarm"
    binary.write_bytes(bytes(range(256)))
    code, doc = document(capsys, "lint", "--format", "json", PAPER, str(bad),
                         str(tmp_path / "missing.swarm"), str(binary), str(tmp_path / "empty"))
    assert code == 2
    assert statuses(doc) == ["ok", "errors", "refused", "refused", "refused"]
    assert doc["files"][1]["summary"]["error"] >= 1
    assert "no such file" in doc["files"][2]["message"]
    assert "not UTF-8" in doc["files"][3]["message"]
    # exit code 2 always says why in `error`: here, the first file that cannot be read
    assert doc["error"] == doc["files"][2]["message"] and doc["result"] is None


def test_lint_missing_file_has_an_error(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 26: `lint --format json` on a missing file gave exit code 2 with `error: null`."""
    missing = tmp_path / "missing.swarm"
    code, doc = document(capsys, "lint", "--format", "json", str(missing))
    assert code == 2 and not doc["ok"]
    assert doc["error"] is not None and str(missing) in doc["error"] \
        and "no such file" in doc["error"]


def test_lint_too_large_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    huge = tmp_path / "huge.swarm"
    huge.write_bytes(b"# padding\n" * (1024 * 1024))
    code, doc = document(capsys, "lint", "--format", "json", str(huge))
    assert code == 2 and statuses(doc) == ["refused"] and "limit" in doc["files"][0]["message"]


def test_lint_stdin(capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    stdin(monkeypatch, Path(PAPER).read_bytes())
    code, doc = document(capsys, "lint", "--format", "json", "--stdin-filename", PAPER, "-")
    assert code == 0 and doc["files"][0]["file"] == PAPER
    # The same diagnostics as the file itself.
    _, direct = document(capsys, "lint", "--format", "json", PAPER)
    assert doc["files"] == direct["files"]


def test_lint_stdin_too_large_or_not_utf8(capsys: pytest.CaptureFixture[str],
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    stdin(monkeypatch, b"mission m\n# caf\xe9\n")
    code, doc = document(capsys, "lint", "--format", "json", "-")
    assert code == 2 and doc["files"][0]["file"] == "<stdin>"
    assert doc["files"][0]["message"].startswith("<stdin>:2: the file is not UTF-8")
    stdin(monkeypatch, b"#" * (5 * 2**20))
    code, doc = document(capsys, "lint", "--format", "json", "-")
    assert code == 2 and "larger than 4.0 MB" in doc["files"][0]["message"]


@pytest.mark.parametrize("argv", [
    ("lint", "--format", "json"),                              # no file
    ("lint", "--format", "json", "--bogus", PAPER),            # unknown option
    ("check", "--format=json", "--backend", "nope", PAPER),    # bad choice
    ("frobnicate", "--format", "json"),                        # no such command
    ("lsp", "--format", "json"),                               # a command without JSON
])
def test_bad_arguments_still_give_one_document(argv: tuple[str, ...],
                                               capsys: pytest.CaptureFixture[str]) -> None:
    code, doc = document(capsys, *argv)
    assert code == 2 and doc["error"] and "error:" in doc["error"]


# --- check ------------------------------------------------------------------------------

def test_check_realizable_unrealizable_errors(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    code, doc = document(capsys, "check", "--format", "json", PAPER)
    assert code == 0 and doc["result"]["realizable"] is True and statuses(doc) == ["ok"]
    code, doc = document(capsys, "check", "--format", "json",
                         "specs/unrealizable/walled_goal.swarm")
    assert code == 1 and doc["result"]["realizable"] is False
    assert doc["result"]["explanation"]["kind"] == "liveness"
    stdin(monkeypatch, BAD.encode())
    code, doc = document(capsys, "check", "--format", "json", "-")
    assert code == 1 and doc["result"] is None and statuses(doc) == ["errors"]
    code, doc = document(capsys, "check", "--format", "json", str(tmp_path))
    assert code == 2 and "is a directory" in doc["files"][0]["message"]


def test_check_with_errors_gives_one_document_not_lint_objects(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    stdin(monkeypatch, BAD.encode())
    _, doc = document(capsys, "check", "--format", "json", "-")
    codes = [d["code"] for d in doc["files"][0]["diagnostics"]]
    assert "E203" in codes


# --- fmt --------------------------------------------------------------------------------

def test_fmt_outcomes(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                      monkeypatch: pytest.MonkeyPatch) -> None:
    messy = tmp_path / "messy.swarm"
    messy.write_text("mission   m\n")
    broken = tmp_path / "broken.swarm"
    broken.write_text("mission m\nguarantee always (a &\n")
    code, doc = document(capsys, "fmt", "--format", "json", "--check", PAPER, str(messy),
                         str(broken))
    assert code == 1 and statuses(doc) == ["unchanged", "would_reformat", "errors"]
    assert messy.read_text() == "mission   m\n"  # --check writes nothing
    code, doc = document(capsys, "fmt", "--format", "json", "--diff", str(messy))
    assert code == 0 and "+mission m\n" in doc["files"][0]["diff"]
    code, doc = document(capsys, "fmt", "--format", "json", str(messy))
    assert code == 0 and statuses(doc) == ["reformatted"] and messy.read_text() == "mission m\n"
    stdin(monkeypatch, b"start  home   line\n")
    code, doc = document(capsys, "fmt", "--format", "json", "-")
    assert code == 0 and doc["files"][0]["formatted"] == "start home line\n"
    code, doc = document(capsys, "fmt", "--format", "json", str(tmp_path / "nope.swarm"))
    assert code == 2 and statuses(doc) == ["refused"]


# --- the other commands -----------------------------------------------------------------

@pytest.mark.slow  # several whole commands
def test_compile_graph_monitor_simulate(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "ctl.json"
    code, doc = document(capsys, "compile", "--format", "json", PAPER, "-o", str(target))
    assert code == 0 and doc["result"]["output"] == str(target) and target.is_file()
    assert doc["result"]["bytes"] == len(target.read_bytes())
    code, doc = document(capsys, "compile", "--format", "json", PAPER, "--name", "not-a-name")
    assert code == 2 and doc["error"].startswith("--name:")
    code, doc = document(capsys, "compile", "--format", "json",
                         "specs/unrealizable/walled_goal.swarm")
    assert code == 1 and doc["result"] is None
    code, doc = document(capsys, "graph", "--format", "json", PAPER)
    assert code == 0 and doc["result"]["graph"]["kind"] == "dfts"
    code, doc = document(capsys, "graph", "--format", "json", PAPER, "-o",
                         str(tmp_path / "no" / "such" / "dir.json"))
    assert code == 2 and "cannot write" in doc["error"]
    code, doc = document(capsys, "monitor", "--format", "json", str(tmp_path / "no-run"))
    assert code == 2 and "cannot read the run record" in doc["error"]
    code, doc = document(capsys, "simulate", "--format", "json", PAPER, "--duration", "-1")
    assert code == 2 and "--duration" in doc["error"]
    run_dir = tmp_path / "run"
    code, doc = document(capsys, "simulate", "--format", "json", PAPER, "--duration", "4",
                         "--out", str(run_dir))
    assert code in (0, 1, 3) and doc["result"]["out"] == str(run_dir)
    code, doc = document(capsys, "monitor", "--format", "json", str(run_dir))
    assert doc["result"]["ok"] == (code != 1) and statuses(doc) == ["ok"]


def test_an_internal_error_still_gives_one_document(capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    import swarmspec.pipeline

    def broken(*args: object, **kwargs: object) -> object:
        raise RuntimeError("boom")

    monkeypatch.setattr(swarmspec.pipeline, "synthesize", broken)
    monkeypatch.setattr(swarmspec.pipeline, "synthesize_abstraction", broken)  # check's
    code, doc = document(capsys, "check", "--format", "json", PAPER)
    assert code == 2 and doc["error"] == "internal error: RuntimeError: boom"


# --- what the docs and the pre-commit hooks promise ----------------------------------------

def test_the_documented_example_follows_the_schema() -> None:
    import re

    text = (ROOT / "docs" / "diagnostics.md").read_text("utf-8")
    (example,) = re.findall(r"```json\n(\{.*?\})\n```", text, re.S)
    jsonschema.validate(json.loads(example), SCHEMA)


@pytest.mark.slow  # several whole commands
def test_pre_commit_hooks_run_lint_and_fmt_check_on_the_specs(
        capsys: pytest.CaptureFixture[str]) -> None:
    """Each hook of .pre-commit-hooks.yaml, as pre-commit runs it: its entry with the staged
    files its `files` pattern selects (here: every shipped mission, which must pass)."""
    import re

    text = (ROOT / ".pre-commit-hooks.yaml").read_text("utf-8")
    hooks = [dict(re.findall(r"^\s*-?\s*(id|entry|files|language):\s*(.+?)\s*$", block, re.M))
             for block in text.split("\n- ")[1:]]
    assert [h["id"] for h in hooks] == ["swarmspec-lint", "swarmspec-fmt",
                                        "swarmspec-lint-system", "swarmspec-fmt-system"]
    specs = sorted(str(p.relative_to(ROOT)) for p in (ROOT / "specs").rglob("*.swarm"))
    for hook in hooks:
        program, *argv = hook["entry"].split()
        assert program == "swarmspec" and hook["language"] in ("python", "system")
        staged = [p for p in [*specs, "README.md"] if re.search(hook["files"], p)]
        assert staged == specs
        assert main([*argv, *staged]) == 0, hook["id"]
    capsys.readouterr()
