"""The language server's feature modules on their own (tests/test_lsp.py drives the server):
positions in UTF-16, formatting edits, quick fixes on every golden, the name index on every
shipped mission, completion contexts, and the save-time checks (cancelled, run a few at a
time)."""

from __future__ import annotations

import asyncio
import random
import time
from multiprocessing.process import BaseProcess
from pathlib import Path

import pytest
from edits import apply
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from lsprotocol import types
from missions import random_mission_text, relayout
from pygls.workspace.position_codec import PositionCodec

from swarmspec.diagnostics import Span
from swarmspec.frontend import load_text
from swarmspec.frontend.formatter import format_text
from swarmspec.lsp import actions, completion, navigation
from swarmspec.lsp.analysis import Analysis, analyse
from swarmspec.lsp.convert import Positions
from swarmspec.lsp.schedule import SaveChecks

ROOT = Path(__file__).resolve().parent.parent
SPECS = sorted((ROOT / "specs").rglob("*.swarm"))
GOLDENS = sorted((ROOT / "tests" / "golden" / "diagnostics").glob("*.swarm"))


def analysed(text: str, name: str = "m.swarm") -> Analysis:
    return analyse("file:///m.swarm", name, text, 1)


def positions(a: Analysis, encoding: str = types.PositionEncodingKind.Utf16) -> Positions:
    return Positions(a.uri, a.source.lines, PositionCodec(encoding))


# --- positions --------------------------------------------------------------------------

def test_columns_are_utf16_code_units_unless_agreed_otherwise() -> None:
    a = analysed("mission m  # 😋 é\nstart home line\n")
    span = Span("m.swarm", 1, 15, 1, 16)  # the 'é', after a character outside the BMP
    assert positions(a).range(span).start == types.Position(0, 15)
    assert positions(a, types.PositionEncodingKind.Utf32).range(span).start == \
           types.Position(0, 14)
    assert positions(a, types.PositionEncodingKind.Utf8).range(span).start == \
           types.Position(0, 17)
    assert positions(a).point(types.Position(0, 15)) == (1, 15)


# --- formatting and quick fixes ---------------------------------------------------------

@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.name)
def test_formatting_a_formatted_file_changes_nothing(path: Path) -> None:
    a = analysed(path.read_text("utf-8"))
    assert actions.formatting(a, positions(a)) == []


@pytest.mark.slow  # the language server's features on every spec
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 5000), noise=st.randoms(use_true_random=False),
       final_newline=st.booleans())
def test_formatting_edits_give_the_formatted_text(seed: int, noise: random.Random,
                                                  final_newline: bool) -> None:
    text = relayout(random_mission_text(seed), noise, comments=True)
    if not final_newline:
        text = text.rstrip("\n")
    a = analysed(text)
    edits = actions.formatting(a, positions(a))
    assert edits is not None
    assert apply(text, edits) == format_text(text).text


def test_formatting_refuses_a_text_that_does_not_parse() -> None:
    a = analysed("mission m\nguarantee always (a &\n")
    assert actions.formatting(a, positions(a)) is None


@pytest.mark.slow  # the language server's features on every spec
@pytest.mark.parametrize("path", GOLDENS, ids=lambda p: p.name)
def test_every_suggested_name_is_a_quick_fix_that_removes_its_diagnostic(path: Path) -> None:
    text = path.read_text("utf-8")
    a = analysed(text, path.name)
    fixes = [(d, actions.replacement(d, a)) for d in a.diagnostics]
    for d, new in fixes:
        if new is None:
            continue
        (action,) = [x for x in actions.quick_fixes(a, (d.span.line, d.span.column),
                                                    (d.span.line, d.span.column), positions(a))
                     if x.title == f"Change to '{new}'"]
        assert action.edit is not None and action.edit.changes is not None
        fixed = apply(text, action.edit.changes[a.uri])
        after = load_text(fixed, path.name).diagnostics
        assert not any(x.code == d.code and x.span.line == d.span.line
                       and x.span.column == d.span.column for x in after), (d, after)


def test_quick_fixes_exist_for_the_usual_typos() -> None:
    text = (ROOT / "specs" / "paper_case.swarm").read_text("utf-8")
    a = analysed(text.replace("start home vertical", "start home verticl").replace(
        "eventually (goal &", "eventually (gaol &"))
    assert sorted(filter(None, (actions.replacement(d, a) for d in a.diagnostics))) == \
           ["goal", "vertical"]


# --- names ------------------------------------------------------------------------------

@pytest.mark.slow  # the language server's features on every spec
@pytest.mark.parametrize("path", SPECS + GOLDENS, ids=lambda p: p.name)
def test_every_name_has_its_declaration_and_references(path: Path) -> None:
    """Wherever a declared name is written, its definition and references come back, and
    renaming it to a fresh name renames exactly those places."""
    text = path.read_text("utf-8")
    a = analysed(text, path.name)
    if a.index is None:
        return
    at = positions(a)
    for o in a.index.occurrences:
        line, column = o.span.line, o.span.column
        refs = navigation.references(a, line, column, at, True)
        target = a.index.definition(o)
        if o.kind not in navigation.RENAMABLE or target is None:
            continue
        assert at.location(target.span) in refs
        assert navigation.definition(a, line, column, at) == at.location(target.span)
        edit = navigation.rename(a, line, column, "fresh_name_", at)
        assert edit is not None and edit.changes is not None
        assert len(edit.changes[a.uri]) == len(refs)


def test_rename_keeps_the_mission_apart_from_the_name() -> None:
    text = (ROOT / "specs" / "warehouse.swarm").read_text("utf-8")
    a = analysed(text)
    line = next(n for n, t in enumerate(text.split("\n"), 1) if t.startswith("input alarm"))
    value = text.split("\n")[line - 1].index("fire") + 1
    edit = navigation.rename(a, line, value, "smoke", positions(a))
    assert edit is not None and edit.changes is not None
    renamed = apply(text, edit.changes[a.uri])
    before, after = load_text(text).mission, load_text(renamed).mission
    assert before is not None and after is not None
    assert after.input("alarm").domain == ("none", "smoke", "intruder")
    assert len(after.guarantees) == len(before.guarantees)
    with pytest.raises(Exception, match="already has a value 'none'"):
        navigation.rename(a, line, value, "none", positions(a))


# --- completion -------------------------------------------------------------------------

@pytest.mark.parametrize(("line", "wanted", "unwanted"), [
    ("only ", {"horizon", "vertical"}, {"dock_a", "guarantee"}),
    ("only horizon in ", {"dock_a", "aisles"}, {"horizon"}),
    ("guarantee always eventually alarm == ", {"none", "fire", "intruder"}, {"dock_a"}),
    ("region more = aisles | ", {"aisles", "cells", "rect"}, {"horizon"}),
    ("input door : ", {"bool"}, {"dock_a"}),
    ("input door : {open, shut} = ", {"open", "shut", "true"}, {"dock_a"}),
    ("workspace 3 ", {"x"}, set()),
    ("formation f = ", set(), {"dock_a", "horizon"}),
    ("# a comment ", set(), {"guarantee"}),
])
def test_completion_contexts(line: str, wanted: set[str], unwanted: set[str]) -> None:
    text = (ROOT / "specs" / "warehouse.swarm").read_text("utf-8") + line + "\n"
    a = analysed(text)
    lines = a.source.lines
    items = completion.complete(completion.names_index(a, len(lines) - 1), lines,
                                len(lines) - 1, len(line) + 1)
    labels = {i.label for i in items}
    assert wanted <= labels and not unwanted & labels


def test_no_completion_inside_a_map() -> None:
    text = (ROOT / "specs" / "warehouse.swarm").read_text("utf-8")
    line = text.split("\n").index("  . # # # . # # # # .") + 1
    a = analysed(text)
    assert completion.complete(a.index, a.source.lines, line, 5) == []


# --- save-time checks -------------------------------------------------------------------

def big_mission(n: int) -> str:
    rows = [" ".join("H" if (c, r) == (0, 0) else "G" if (c, r) == (n - 1, n - 1) else "."
                     for c in range(n)) for r in reversed(range(n))]
    return "\n".join(["mission big", f"workspace {n} x {n} cell 1.0", "map",
                      *("  " + row for row in rows), "end", "legend", "  H = home", "  G = goal",
                      "end", "swarm", "  robots 3", "end",
                      "formation line = (-0.35, 0) (0, 0) (0.35, 0)",
                      "start home line", "guarantee always eventually goal",
                      "guarantee always eventually home", ""])


def started(checks: SaveChecks, uri: str) -> BaseProcess | None:
    """The process of the document's check, once it has started."""
    job = checks.running.get(uri)
    return None if job is None or job.process is None or job.process.pid is None else job.process


@pytest.mark.slow  # the language server's features on every spec
def test_save_checks_find_what_check_finds_and_can_be_cancelled() -> None:
    async def scenario() -> None:
        checks = SaveChecks()
        try:
            text = (ROOT / "specs" / "unrealizable" / "walled_goal.swarm").read_text("utf-8")
            outcome = await checks.run("u", "walled_goal.swarm", text)
            assert outcome is not None and outcome.summary.startswith("unrealizable")
            assert [d.code for d in outcome.verdict] == ["unrealizable"]
            # A million cells: the check takes ~20 s here, and never under a few seconds.
            task = asyncio.ensure_future(checks.run("u", "big.swarm", big_mission(1000)))
            while (process := started(checks, "u")) is None:
                await asyncio.sleep(0.05)
            await asyncio.sleep(0.5)
            assert process.is_alive()  # at work
            t0 = time.perf_counter()
            checks.cancel("u")
            assert await task is None  # cancelled: no outcome to publish
            while process.is_alive() and time.perf_counter() - t0 < 5.0:
                await asyncio.sleep(0.05)
            assert not process.is_alive()
        finally:
            checks.close()

    asyncio.run(scenario())


@pytest.mark.slow  # three save-time checks, one after the other
def test_save_checks_run_a_few_at_a_time_the_document_asked_last_first() -> None:
    text = (ROOT / "specs" / "warehouse.swarm").read_text("utf-8")

    async def scenario() -> list[tuple[str, bool]]:
        checks, ended = SaveChecks(limit=1), []

        async def check(uri: str) -> None:
            outcome = await checks.run(uri, "warehouse.swarm", text)
            ended.append((uri, outcome is not None))
            assert len(checks.running) <= 1

        try:
            tasks = [asyncio.ensure_future(check(uri)) for uri in "abc"]
            await asyncio.sleep(0)  # a runs, b and c wait
            tasks.append(asyncio.ensure_future(check("b")))  # b again: the first b is dropped
            await asyncio.wait_for(asyncio.gather(*tasks), 120)
            return ended
        finally:
            checks.close()

    assert asyncio.run(scenario()) == [("b", False), ("a", True), ("b", True), ("c", True)]
