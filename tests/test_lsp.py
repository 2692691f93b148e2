"""`swarmspec lsp` driven as an editor drives it: the real server, over stdio (pytest-lsp).

Every answer is checked for its content: the diagnostics are `lint --format json`'s, hovers
say what the mission resolves to, edits are applied and the result linted again.
"""

from __future__ import annotations

import asyncio
import io
import json
import sys
from collections.abc import AsyncIterator, Callable, Sequence
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import pytest
import pytest_lsp
from edits import apply
from lsprotocol import types
from pytest_lsp import ClientServerConfig, LanguageClient, client_capabilities

from swarmspec.cli import main
from swarmspec.controller.params import param_specs
from swarmspec.frontend import load_text
from swarmspec.frontend.formatter import format_text

ROOT = Path(__file__).resolve().parent.parent
SERVER = [str(Path(sys.executable).with_name("swarmspec")), "lsp", "--stdio"]
PAPER = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
SHAFT = (ROOT / "specs" / "corridor_shaft.swarm").read_text("utf-8")  # regions, `only` rules
WAREHOUSE = (ROOT / "specs" / "warehouse.swarm").read_text("utf-8")
TIMEOUT = 60.0  # a busy machine; each wait normally takes milliseconds


@pytest_lsp.fixture(  # type: ignore[untyped-decorator]  # pytest-lsp's fixture() is unannotated
    config=ClientServerConfig(server_command=SERVER))
async def client(lsp_client: LanguageClient) -> AsyncIterator[None]:
    await lsp_client.initialize_session(types.InitializeParams(
        capabilities=client_capabilities("visual-studio-code")))
    yield
    await lsp_client.shutdown_session()


# --- helpers ----------------------------------------------------------------------------

def write(tmp_path: Path, text: str, name: str = "m.swarm") -> tuple[Path, str]:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path, path.as_uri()


def open_doc(client: LanguageClient, uri: str, text: str, version: int = 1) -> None:
    client.text_document_did_open(types.DidOpenTextDocumentParams(
        types.TextDocumentItem(uri=uri, language_id="swarm", version=version, text=text)))


def change_doc(client: LanguageClient, uri: str, text: str, version: int) -> None:
    client.text_document_did_change(types.DidChangeTextDocumentParams(
        types.VersionedTextDocumentIdentifier(uri=uri, version=version),
        [types.TextDocumentContentChangeWholeDocument(text=text)]))


async def diagnostics(client: LanguageClient, uri: str,
                      until: Callable[[Sequence[types.Diagnostic]], bool] = lambda d: True
                      ) -> Sequence[types.Diagnostic]:
    """Wait for the published diagnostics of `uri` to satisfy `until`."""
    async def wait() -> Sequence[types.Diagnostic]:
        while uri not in client.diagnostics or not until(client.diagnostics[uri]):
            await client.wait_for_notification(types.TEXT_DOCUMENT_PUBLISH_DIAGNOSTICS)
        return client.diagnostics[uri]
    return await asyncio.wait_for(wait(), TIMEOUT)


def lint_json(path: Path) -> list[dict[str, Any]]:
    out = io.StringIO()
    with redirect_stdout(out):
        main(["lint", "--format", "json", str(path)])
    (entry,) = json.loads(out.getvalue())["files"]
    diagnostics: list[dict[str, Any]] = entry["diagnostics"]
    return diagnostics


def as_lint(d: types.Diagnostic) -> tuple[Any, ...]:
    r = d.range
    related = [(i.message, i.location.range.start.line + 1, i.location.range.start.character + 1)
               for i in d.related_information or ()]
    return (d.code, d.severity, r.start.line + 1, r.start.character + 1, r.end.line + 1,
            r.end.character + 1, d.message, related)


def expected(d: dict[str, Any]) -> tuple[Any, ...]:
    """A `lint --format json` diagnostic as the server must publish it (all ASCII here, so a
    UTF-16 column is a character column)."""
    severity = {"error": 1, "warning": 2, "info": 3}[d["severity"]]
    message = "\n".join([d["message"], *(f"note: {n['message']}" for n in d["notes"]
                                         if n["span"] is None),
                         *([f"help: {d['suggestion']}"] if d["suggestion"] else [])])
    related = [(n["message"], n["span"]["line"], n["span"]["column"]) for n in d["notes"]
               if n["span"] is not None]
    s = d["span"]
    return (d["code"], severity, s["line"], s["column"], s["end_line"], s["end_column"],
            message, related)


def position(text: str, needle: str, occurrence: int = 0, offset: int = 0) -> types.Position:
    """The position of the `occurrence`-th `needle` in `text` (plus `offset` characters)."""
    at = -1
    for _ in range(occurrence + 1):
        at = text.index(needle, at + 1)
    at += offset
    line = text.count("\n", 0, at)
    return types.Position(line, at - (text.rfind("\n", 0, at) + 1))


def hover_text(result: types.Hover | None) -> str:
    assert result is not None and isinstance(result.contents, types.MarkupContent)
    return result.contents.value


# --- diagnostics ------------------------------------------------------------------------

BROKEN = PAPER.replace("start home vertical", "start hme vertical").replace(
    "guarantee always eventually battery", "guarantee always eventually batery").replace(
    "  mu 1.5", "  mu 1.5\n  mu 2")


@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_diagnostics_on_open_are_those_of_lint(client: LanguageClient,
                                                     tmp_path: Path) -> None:
    path, uri = write(tmp_path, BROKEN)
    open_doc(client, uri, BROKEN)
    published = await diagnostics(client, uri)
    wanted = lint_json(path)
    assert {d["code"] for d in wanted} >= {"E203", "E205", "E104"}
    assert [as_lint(d) for d in published] == [expected(d) for d in wanted]
    assert all(d.source == "swarmspec" for d in published)


@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_diagnostics_follow_changes(client: LanguageClient, tmp_path: Path) -> None:
    _, uri = write(tmp_path, SHAFT)
    open_doc(client, uri, SHAFT)
    await diagnostics(client, uri, lambda ds: [d.code for d in ds] == ["I701"])
    change_doc(client, uri, SHAFT.replace("start home vertical", "start hme vertical"), 2)
    published = await diagnostics(client, uri, lambda ds: any(d.code == "E203" for d in ds))
    e203 = next(d for d in published if d.code == "E203")
    assert e203.range.start == position(SHAFT, "home vertical")
    assert e203.message.endswith("help: did you mean 'home'?")
    # No mission while the text has errors: hover answers from the last one, and says so.
    stale = hover_text(await client.text_document_hover_async(types.HoverParams(
        types.TextDocumentIdentifier(uri), position(SHAFT, "only horizon in corridor",
                                                    offset=16))))
    assert stale.startswith("region `corridor`: 3 cells")
    assert stale.endswith("*(from the last version of the file without errors)*")
    change_doc(client, uri, SHAFT, 3)
    await diagnostics(client, uri, lambda ds: [d.code for d in ds] == ["I701"])


@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_save_runs_the_abstraction_and_synthesis(client: LanguageClient,
                                                       tmp_path: Path) -> None:
    text = (ROOT / "specs" / "unrealizable" / "walled_goal.swarm").read_text("utf-8")
    text += "formation wide = (-3, 0) (0, 0) (3, 0)\n"  # wider than the map: W702
    path, uri = write(tmp_path, text)
    open_doc(client, uri, text)
    client.text_document_did_save(types.DidSaveTextDocumentParams(
        types.TextDocumentIdentifier(uri)))
    published = await diagnostics(client, uri,
                                  lambda ds: any(d.code == "unrealizable" for d in ds))
    (verdict,) = [d for d in published if d.code == "unrealizable"]
    assert verdict.source == "swarmspec check"
    assert verdict.range.start == position(text, "guarantee always eventually goal")
    assert "unrealizable" in verdict.message
    # Everything `lint` says is there too, W702 included.
    lint = [expected(d) for d in lint_json(path)]
    assert "W702" in [d[0] for d in lint]
    assert [as_lint(d) for d in published if d.code != "unrealizable"] == lint


# --- hover ------------------------------------------------------------------------------

@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_hover(client: LanguageClient, tmp_path: Path) -> None:
    _, uri = write(tmp_path, WAREHOUSE)
    open_doc(client, uri, WAREHOUSE)
    await diagnostics(client, uri)
    mission = load_text(WAREHOUSE).mission
    assert mission is not None

    async def at(needle: str, occurrence: int = 0, offset: int = 0) -> str:
        return hover_text(await client.text_document_hover_async(types.HoverParams(
            types.TextDocumentIdentifier(uri), position(WAREHOUSE, needle, occurrence, offset))))

    dock = await at("dock_a", 1)  # in a guarantee
    cells = sorted(mission.region("dock_a").cells, key=lambda c: (c[1], c[0]))
    assert dock.startswith("region `dock_a`: 2 cells, 2 m²")
    assert " ".join(f"({c},{r})" for c, r in cells) in dock
    triangle = await at("triangle = ", offset=2)
    assert "offsets from the centroid (m): (0, 0.3) (-0.26, -0.15) (0.26, -0.15)" in triangle
    assert "fits in " in triangle and "free cells" in triangle
    alarm = await at("alarm : {")
    assert "input `alarm`: one of {none, fire, intruder}" in alarm and "initially `none`" in alarm
    settle = await at("settle_time")
    spec = param_specs()["settle_time"]
    assert spec.meaning in settle and f"[{spec.unit}]" in settle and "default 4.0" in settle
    assert "this mission: 4.0" in settle
    glyph = await at("M . .")
    assert glyph.startswith("cell (0,6), glyph `M`: free, centre (0.5, 6.5) m; in `muster`")
    clause = await at("guarantee always (alarm")
    assert clause.startswith("guarantee (safety)")
    evacuate = await at("evacuate", 1)
    assert evacuate == "define `evacuate` = `alarm == fire`"


# --- navigation -------------------------------------------------------------------------

@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_definition_references_rename(client: LanguageClient, tmp_path: Path) -> None:
    path, uri = write(tmp_path, PAPER)
    open_doc(client, uri, PAPER)
    await diagnostics(client, uri)
    doc = types.TextDocumentIdentifier(uri)

    found = await client.text_document_definition_async(types.DefinitionParams(
        doc, position(PAPER, "home vertical")))
    assert isinstance(found, types.Location) and found.uri == uri
    assert found.range.start == position(PAPER, "H = home", offset=4)

    refs = await client.text_document_references_async(types.ReferenceParams(
        text_document=doc, position=position(PAPER, "battery :"),
        context=types.ReferenceContext(include_declaration=True)))
    assert refs is not None
    lines = [r.range.start.line + 1 for r in refs]
    assert lines == [n for n, line in enumerate(PAPER.split("\n"), 1)
                     for _ in range(line.split("#")[0].count("battery"))]

    battery = position(PAPER, "next battery", offset=5)
    edit = await client.text_document_rename_async(types.RenameParams(
        text_document=doc, position=battery, new_name="charge"))
    assert edit is not None and edit.changes is not None
    renamed = apply(PAPER, edit.changes[uri])
    assert len(edit.changes[uri]) == len(refs)
    assert "battery" not in "\n".join(line.split("#")[0] for line in renamed.split("\n"))
    result = load_text(renamed)
    assert result.ok and result.mission is not None
    assert [i.name for i in result.mission.inputs] == ["charge"]

    with pytest.raises(Exception, match="already the name of a region"):
        await client.text_document_rename_async(types.RenameParams(
            text_document=doc, position=battery, new_name="goal"))
    with pytest.raises(Exception, match="reserved word"):
        await client.text_document_rename_async(types.RenameParams(
            text_document=doc, position=battery, new_name="always"))
    assert await client.text_document_prepare_rename_async(types.PrepareRenameParams(
        doc, position(PAPER, "obstacle"))) is None  # built in: no declaration to rename


# --- completion -------------------------------------------------------------------------

@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_completion_in_context(client: LanguageClient, tmp_path: Path) -> None:
    text = SHAFT + "start \nguarantee always eventually (goal & \nguarantee always tr\n"
    text = text.replace("  slack_weight 10\n", "  slack_weight 10\n  \n")
    _, uri = write(tmp_path, text)
    open_doc(client, uri, text)
    await diagnostics(client, uri)
    doc = types.TextDocumentIdentifier(uri)

    async def labels(pos: types.Position) -> dict[str, str]:
        result = await client.text_document_completion_async(types.CompletionParams(doc, pos))
        assert isinstance(result, types.CompletionList)
        return {item.label: item.detail or "" for item in result.items}

    start = await labels(position(text, "start \n", offset=6))
    assert {k for k, v in start.items() if v == "region"} == {
        "home", "goal", "corridor", "shaft", "obstacle"}
    formations = await labels(position(text, "start home vertical", offset=11))
    assert {k for k, v in formations.items() if v == "formation"} == {
        "horizon", "vertical", "triangle"}
    formula = await labels(position(text, "(goal & \n", offset=8))
    assert {"battery", "goal", "triangle", "always", "eventually", "next", "not"} <= set(formula)
    assert "guarantee" not in formula
    partial = await labels(position(text, "always tr\n", offset=9))
    assert {"triangle", "true"} <= set(partial)
    block = await labels(position(text, "  \nend", offset=2))
    assert {k for k, v in block.items() if v == "param"} == set(param_specs("control"))
    assert "end" in block
    statement = await labels(types.Position(len(text.split("\n")) - 1, 0))
    assert {"assume", "guarantee", "region", "formation", "map"} <= set(statement)


# --- edits ------------------------------------------------------------------------------

@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_formatting_and_quick_fixes(client: LanguageClient, tmp_path: Path) -> None:
    messy = PAPER.replace("formation horizon  =", "formation   horizon=").replace(
        "guarantee always eventually (goal & triangle)",
        "guarantee  always eventually(gaol&triangle)")
    _, uri = write(tmp_path, messy)
    open_doc(client, uri, messy)
    published = await diagnostics(client, uri)
    doc = types.TextDocumentIdentifier(uri)

    edits = await client.text_document_formatting_async(types.DocumentFormattingParams(
        text_document=doc, options=types.FormattingOptions(tab_size=2, insert_spaces=True)))
    assert edits is not None and len(edits) == 2  # only the two lines that change
    formatted = format_text(messy).text
    assert apply(messy, edits) == formatted == PAPER.replace("eventually (goal",
                                                             "eventually (gaol")

    (typo,) = [d for d in published if d.code == "E205"]
    actions = await client.text_document_code_action_async(types.CodeActionParams(
        text_document=doc, range=typo.range,
        context=types.CodeActionContext(diagnostics=[typo])))
    assert actions is not None
    (fix,) = actions
    assert isinstance(fix, types.CodeAction) and fix.title == "Change to 'goal'"
    assert fix.edit is not None and fix.edit.changes is not None
    fixed = apply(messy, fix.edit.changes[uri])
    assert load_text(fixed).ok


@pytest.mark.slow  # a language server process
@pytest.mark.asyncio
async def test_document_symbols(client: LanguageClient, tmp_path: Path) -> None:
    _, uri = write(tmp_path, SHAFT)
    open_doc(client, uri, SHAFT)
    await diagnostics(client, uri)
    found = await client.text_document_document_symbol_async(types.DocumentSymbolParams(
        types.TextDocumentIdentifier(uri)))
    assert found is not None
    names = [s.name for s in found if isinstance(s, types.DocumentSymbol)]
    assert names[:6] == ["corridor_shaft", "workspace", "map", "legend", "corridor", "shaft"]
    legend = next(s for s in found if isinstance(s, types.DocumentSymbol) and s.name == "legend")
    assert [c.name for c in legend.children or ()] == ["home", "goal"]
    assert "guarantee" in names and "control" in names
