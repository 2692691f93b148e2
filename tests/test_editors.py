"""The VS Code package (editors/vscode): its TextMate grammar, run by the tokenizer VS Code
itself uses (vscode-textmate on vscode-oniguruma, from npm), against the front end's own
lexer, on every shipped mission, every golden and re-laid-out variants of the specs.

The npm packages are installed into editors/vscode/node_modules (ignored by git) the first
time; without node the test is skipped, saying so.
"""

from __future__ import annotations

import json
import random
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest
from missions import relayout

from swarmspec.frontend.tokens import KEYWORD_TEXT, MAP_BLOCK, NEWLINE, lex
from swarmspec.lsp.analysis import analyse

pytestmark = pytest.mark.slow  # npm: installs and runs the VS Code grammar's test

ROOT = Path(__file__).resolve().parent.parent
VSCODE = ROOT / "editors" / "vscode"
GRAMMAR = VSCODE / "syntaxes" / "swarm.tmLanguage.json"
SPECS = sorted((ROOT / "specs").rglob("*.swarm"))
GOLDENS = sorted((ROOT / "tests" / "golden" / "diagnostics").glob("*.swarm"))

Scopes = list[list[tuple[int, int, list[str]]]]

SYMBOLS = {"!", "&", "|", "->", "<->", "[]", "<>", "==", "!="}
PUNCTUATION = {"(": "punctuation.", ")": "punctuation.", ",": "punctuation.",
               ":": "punctuation.", "{": "punctuation.", "}": "punctuation.",
               "=": "keyword.operator.assignment", "..": "keyword.operator.range"}


@pytest.fixture(scope="module")
def corpus(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    """The shipped missions, the goldens, and each spec written with other spaces, tabs and
    packed map rows (what `fmt` would undo)."""
    out = tmp_path_factory.mktemp("relaid")
    variants = []
    for k, spec in enumerate(SPECS):
        path = out / f"relaid_{spec.name}"
        path.write_text(relayout(spec.read_text("utf-8"), random.Random(k), comments=True))
        variants.append(path)
    return SPECS + GOLDENS + variants


@pytest.fixture(scope="module")
def tokenized(corpus: list[Path]) -> dict[str, Scopes]:
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node/npm not found: the TextMate grammar test needs them (docs/editors.md)")
    if not (VSCODE / "node_modules" / "vscode-textmate").is_dir():
        subprocess.run([npm, "ci", "--no-audit", "--no-fund"], cwd=VSCODE, check=True,
                       capture_output=True, timeout=600)
    done = subprocess.run([node, str(VSCODE / "test" / "tokenize.js"), str(GRAMMAR),
                           *map(str, corpus)], capture_output=True, text=True, check=True,
                          timeout=300)
    raw: dict[str, Any] = json.loads(done.stdout)
    return {name: [[(a, b, scopes) for a, b, scopes in line] for line in lines]
            for name, lines in raw.items()}


def scope_at(lines: Scopes, line: int, column: int) -> str:
    """The innermost scope of the character at a 1-based line and column."""
    return next(scopes[-1] for a, b, scopes in lines[line - 1] if a <= column - 1 < b)


def test_no_character_is_left_without_a_scope(tokenized: dict[str, Scopes],
                                              corpus: list[Path]) -> None:
    for path in corpus:
        text = path.read_text("utf-8").split("\n")
        lines = tokenized[str(path)]
        for n, line in enumerate(text, 1):
            for k, ch in enumerate(line.rstrip("\r"), 1):
                if ch.strip():
                    scope = scope_at(lines, n, k)
                    assert scope != "source.swarm" and not scope.startswith("meta."), \
                        f"{path.name}:{n}:{k}: {ch!r} has no scope of its own ({scope})"


def expected_scope(kind: str, text: str, occurrence: Any) -> tuple[str, ...]:
    """The scope prefixes a token of this terminal may have."""
    if kind in ("TRUE", "FALSE"):
        return ("constant.language.boolean",)
    if kind == "NUMBER":
        return ("constant.numeric",)
    if kind == "GLYPH":
        return ("constant.character.glyph",)
    if text in PUNCTUATION and kind in KEYWORD_TEXT:
        return (PUNCTUATION[text],)
    if text in SYMBOLS:
        return ("keyword.operator",)
    if kind in KEYWORD_TEXT:
        return ("keyword.", "storage.type.")
    assert kind == "NAME", kind
    if text in ("true", "false"):  # a name only where a value is compared (`b == false`, E208)
        return ("constant.language.boolean",)
    if occurrence is None:  # the mission's name, or a name as a block's value (`solver daqp`)
        return ("entity.name.namespace", "constant.other.value")
    if occurrence.kind == "param":
        return ("variable.parameter",)
    if occurrence.declaration:
        return ("entity.name.",)
    return ("support.constant.region",) if text == "obstacle" else ("variable.other",)


def test_scopes_follow_the_front_ends_tokens(tokenized: dict[str, Scopes],
                                             corpus: list[Path]) -> None:
    checked = 0
    for path in corpus:
        text = path.read_text("utf-8")
        lexed = lex(text)
        index = analyse("file:///x", str(path), text, None).index
        if lexed is None or index is None:
            continue  # a golden the front end rejects whole: only the coverage test applies
        lines = tokenized[str(path)]
        for comment in lexed.comments:
            assert scope_at(lines, comment.line, comment.column).startswith("comment.line")
        for token in lexed.tokens:
            if token.kind == NEWLINE:
                continue
            if token.kind == MAP_BLOCK:
                check_map(lines, token.text, token.line, token.column, path)
                continue
            occurrence = index.at(token.line, token.column)
            scope = scope_at(lines, token.line, token.column)
            wanted = expected_scope(token.kind, token.text, occurrence)
            assert scope.startswith(wanted), \
                f"{path.name}:{token.line}:{token.column}: {token.text!r} is {scope}, not {wanted}"
            checked += 1
    assert checked > 1000


def check_map(lines: Scopes, block: str, first_line: int, column: int, path: Path) -> None:
    rows = block.split("\n")  # the first from the `map` keyword on, the others whole lines
    assert scope_at(lines, first_line, column).startswith("keyword.control.block")
    for k, row in enumerate(rows[1:-1], 1):
        for column, glyph in enumerate(row, 1):
            if glyph.strip():
                wanted = {"#": "obstacle", ".": "free"}.get(glyph, "glyph")
                scope = scope_at(lines, first_line + k, column)
                assert scope == f"constant.character.{wanted}.swarm", \
                    f"{path.name}:{first_line + k}:{column}: {glyph!r} is {scope}"
    end = rows[-1].index("end") + 1
    assert scope_at(lines, first_line + len(rows) - 1, end).startswith("keyword.control.block")


def test_manifest_starts_the_server_and_declares_the_grammar() -> None:
    manifest = json.loads((VSCODE / "package.json").read_text("utf-8"))
    (language,) = manifest["contributes"]["languages"]
    (grammar,) = manifest["contributes"]["grammars"]
    assert language["extensions"] == [".swarm"] and grammar["language"] == language["id"]
    assert (VSCODE / grammar["path"]).resolve() == GRAMMAR
    assert json.loads(GRAMMAR.read_text("utf-8"))["scopeName"] == grammar["scopeName"]
    setting = manifest["contributes"]["configuration"]["properties"]["swarmspec.server.command"]
    assert setting["default"] == ["swarmspec", "lsp"]
    config = json.loads((VSCODE / language["configuration"]).read_text("utf-8"))
    assert config["comments"]["lineComment"] == "#"
    extension = (VSCODE / "extension.js").read_text("utf-8")  # reads that setting
    assert 'getConfiguration("swarmspec")' in extension and '"server.command"' in extension
    assert manifest["main"] == "./extension.js"
