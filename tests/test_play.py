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


TRAP = """\
# The only way to the goal crosses the trap, and from the trap the swarm must be at the goal
# next, two cells away: a move into the trap leaves it no legal move the turn after.
mission trap_on_the_way
workspace 5 x 1 cell 1.0
map
  H . T . G
end
legend
  H = home
  T = trap
  G = goal
end
swarm
  robots 2
  radius 0.05
  separation 0.3
end
formation pair = (-0.2, 0) (0.2, 0)
start home pair
guarantee always (trap -> next goal)
guarantee always eventually goal
"""
LOSES = ("  -- loses 'guarantee always (trap -> next goal)': from there the environment can "
         "leave the swarm no move it allows within 1 turn")


def test_a_move_that_loses_a_safety_guarantee_later_is_marked_and_listed_last(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 24: play looked one step ahead, so it offered 'east to (2,0)' into the trap
    like any other move, and the turn after told the user the swarm had no legal move."""
    spec = tmp_path / "trap.swarm"
    spec.write_text(TRAP, "utf-8")
    out = play(monkeypatch, capsys, str(spec), "2\n\n\n\n\nq\n")
    assert "  3. east to (2,0) in pair" + LOSES in out.splitlines()
    assert "  1. stay at (1,0) in pair" in out and "  2. west to (0,0) in pair" in out
    # Enter takes the first entry: never the marked one, so the swarm is never blocked
    assert "no move the safety guarantees allow" not in out
    # the mark tells the truth: taken anyway, the move leaves the swarm blocked
    taken = play(monkeypatch, capsys, str(spec), "2\n3\n\nq\n")
    assert taken.splitlines()[-1] == ("  the swarm has no move the safety guarantees allow: "
                                      "the environment wins")
