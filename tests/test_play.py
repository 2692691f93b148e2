"""`swarmspec play` in the terminal: the map with the regions' legend letters, each option's
direction and formation, and the guarantee the strategy pursues, quoted (issue 26)."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

from swarmspec.cli import main

UNREAL = "specs/unrealizable"


@pytest.fixture(autouse=True)
def _at_root(repo_root: Path) -> None:
    """Paths in the output are relative to the repository root."""


def play(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], spec: str,
         keys: str, *options: str) -> str:
    monkeypatch.setattr(sys, "stdin", io.StringIO(keys))
    assert main(["play", spec, *options]) == 0
    return capsys.readouterr().out


def test_the_map_shows_the_regions_by_their_legend_letters(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """In a walled-goal mission the goal was invisible: only `.`, `#` and `@` were drawn."""
    out = play(monkeypatch, capsys, f"{UNREAL}/walled_goal.swarm", "q\n")
    lines = out.splitlines()
    assert "    (@ the swarm, # obstacle, . free, H home, G goal)" in lines
    first = lines.index("step 0: (0,0) vertical")
    assert lines[first + 1:first + 6] == ["    . . # G #", "    . . # # #", "    . . . . .",
                                          "    . . . . .", "    @ . . . ."]


def test_options_say_direction_and_formation(monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    out = play(monkeypatch, capsys, f"{UNREAL}/walled_goal.swarm", "q\n")
    assert "  1. stay at (0,0) in vertical" in out
    assert "  2. east to (1,0) in vertical" in out
    assert "  3. north to (0,1) in vertical" in out
    assert "  4. switch to horizon at (0,0) (from vertical)" in out


def test_the_strategy_quotes_the_guarantee_it_pursues(monkeypatch: pytest.MonkeyPatch,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    """It said "pursuing guarantee 1"."""
    out = play(monkeypatch, capsys, "specs/paper_case.swarm", "1\nq\n", "--quiet")
    assert "(pursuing specs/paper_case.swarm:58:1: 'guarantee always eventually " \
           "(goal & triangle)')" in out
    assert "pursuing guarantee 1" not in out
    assert "    (@ the swarm, # obstacle, . free, H home, G goal)" in out
