"""`swarmspec explain` and `swarmspec play` from the command line, and `check`'s reason line."""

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
UNREAL = "specs/unrealizable"


@pytest.fixture(autouse=True)
def _at_root(repo_root: Path) -> None:
    """Paths in the output are relative to the repository root."""


def document(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any]]:
    code = main(list(argv))
    doc = json.loads(capsys.readouterr().out)
    jsonschema.validate(doc, SCHEMA)
    assert doc["command"] == argv[0] and doc["exit_code"] == code
    return code, doc


def test_explain_text_reason_first(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explain", f"{UNREAL}/battery_drain.swarm"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[0] == f"{UNREAL}/battery_drain.swarm: unrealizable"
    assert out[1].startswith("  reason: environment counter-play: from (0,0) vertical")
    assert any("guarantee always eventually (goal & battery)" in line for line in out)
    assert any(line.strip().startswith("loop>") for line in out)
    assert any("is never met" in line for line in out)


def test_explain_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc = document(capsys, "explain", "--format", "json",
                         f"{UNREAL}/door_never_opens.swarm")
    assert code == 1
    result = doc["result"]
    assert result["reason"]["class"] == "conflicting-assumptions"
    assert [c["text"] for c in result["core"]["assumptions"]] == ["always (!door -> next !door)"]
    assert result["core"]["assumptions_role"] == "conflict"
    play = result["counter_play"]
    assert play["steps"][0] == {"step": 0, "cell": [0, 1], "formation": "line",
                                "inputs": {"door": False}}
    assert play["loop"] is not None and play["denied"]["text"] == "always eventually goal"


@pytest.mark.slow  # whole explain runs
def test_explain_pruned_moves_by_kind(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc = document(capsys, "explain", "--format", "json",
                         f"{UNREAL}/pruned_switch.swarm")
    assert code == 1 and doc["result"]["reason"]["class"] == "unreachable-pruned"
    (kind,) = doc["result"]["pruned"]
    assert kind["kind"] == "a switch from 'line' to 'wide'" and kind["reason"] == "slow"
    assert "settle_time >=" in kind["fix"]
    assert [2, 0] in [m[0] for m in kind["moves"]]


def test_explain_realizable(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc = document(capsys, "explain", "--format", "json", "specs/corridor.swarm")
    assert code == 0 and doc["result"]["realizable"] and doc["result"]["reason"] is None


def test_explain_plot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "counter.png"
    assert main(["explain", f"{UNREAL}/battery_drain.swarm", "--plot", str(out)]) == 1
    assert out.read_bytes().startswith(b"\x89PNG")
    assert f"counter-play drawn: {out}" in capsys.readouterr().out


@pytest.mark.slow  # whole explain runs
@pytest.mark.parametrize("spec, flag, query, status, words", [
    ("specs/contract_example.swarm", "--state", "(0,0) vertical", "present", "is in"),
    (f"{UNREAL}/wide_goal.swarm", "--state", "(3,2) wide", "geometry",
     "overlaps obstacle cell (2,2)"),
    ("specs/contract_example.swarm", "--state", "(1,0) vertical", "only",
     "line 36: only horizon may be used in 'corridor'"),
    (f"{UNREAL}/wide_goal.swarm", "--move", "(2,1) wide -> (3,1) wide", "present", "is in"),
    (f"{UNREAL}/wide_goal.swarm", "--move", "(3,1) wide -> (3,2) wide", "geometry",
     "state (3,2) wide does not exist"),
    ("specs/contract_example.swarm", "--move", "(0,0) vertical -> (1,0) vertical", "only",
     "line 36"),
    (f"{UNREAL}/slow_robots.swarm", "--move", "(0,0) line -> (1,0) line", "pruned",
     "too slow"),
    (f"{UNREAL}/pruned_switch.swarm", "--move", "(3,0) line -> (3,0) wide", "pruned",
     "settle_time >="),
])
def test_explain_state_and_move(capsys: pytest.CaptureFixture[str], spec: str, flag: str,
                                query: str, status: str, words: str) -> None:
    code, doc = document(capsys, "explain", "--format", "json", spec, flag, query)
    assert code == 0
    answer = doc["result"]["query"]
    assert answer["status"] == status and words in answer["message"], answer
    assert main(["explain", spec, flag, query]) == 0
    line = capsys.readouterr().out.splitlines()[0]
    assert line.startswith(query) and (status == "present" or f"absent ({status})" in line)


def test_explain_bad_query(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["explain", "specs/paper_case.swarm", "--state", "(0,0)"]) == 2
    assert 'write a state as "(c,r) FORMATION"' in capsys.readouterr().err


def test_check_prints_the_reason_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", f"{UNREAL}/closed_corridor.swarm"]) == 1
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("  reason: unreachable (only rules): line 31: "
                             "'only column in corridor' closes the way")
    code, doc = document(capsys, "check", "--format", "json", f"{UNREAL}/walled_goal.swarm")
    assert doc["result"]["reason"]["class"] == "unreachable-walls"
    assert [2, 4] in doc["result"]["reason"]["cells"]


def _play(monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str], spec: str,
          keys: str) -> str:
    monkeypatch.setattr(sys, "stdin", io.StringIO(keys))
    assert main(["play", spec]) == 0
    return capsys.readouterr().out


def test_play_against_the_counter_strategy(monkeypatch: pytest.MonkeyPatch,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    """The user drives the swarm home -> goal along the bottom row and up; the environment
    drains the battery once the swarm has left home."""
    keys = "2\n2\n2\n2\n2\n2\nq\n"  # east x 3, then north x 3 (each the 2nd entry)
    out = _play(monkeypatch, capsys, f"{UNREAL}/battery_drain.swarm", keys)
    assert "you move the swarm" in out
    assert "step 3: (3,0) vertical" in out and "step 6: (3,3) vertical" in out
    assert "the environment sets battery = false" in out
    assert out.rstrip().endswith("keeps it from the core's guarantees")


def test_play_blocked(monkeypatch: pytest.MonkeyPatch,
                      capsys: pytest.CaptureFixture[str]) -> None:
    out = _play(monkeypatch, capsys, f"{UNREAL}/start_breaks_safety.swarm", "")
    assert "no move the safety guarantees allow: the environment wins" in out


def test_play_with_the_strategy(monkeypatch: pytest.MonkeyPatch,
                                capsys: pytest.CaptureFixture[str]) -> None:
    out = _play(monkeypatch, capsys, "specs/paper_case.swarm", "1\n2\nx\n2\n")
    assert "you set the inputs" in out
    pursued = ("(pursuing specs/paper_case.swarm:58:1: 'guarantee always eventually "
               "(goal & triangle)')")
    assert f"step 0: the swarm moves: stay at (0,0) in vertical {pursued}" in out
    assert "pick a number from 1 to 2" in out
    assert "step 2: the swarm moves: north to (0,2) in vertical" in out
    assert out.rstrip().endswith("stopped")


@pytest.mark.slow  # whole explain runs
def test_graph_dfts_pruned_marks_dropped_moves(capsys: pytest.CaptureFixture[str]) -> None:
    code, doc = document(capsys, "graph", f"{UNREAL}/slow_robots.swarm", "--what", "dfts",
                         "--pruned", "--format", "json")
    graph = doc["result"]["graph"]
    assert code == 0 and graph["pruned_edges"]
    edges = {(e["from"], e["to"], e["action"]) for e in graph["edges"]}
    for e in graph["pruned_edges"]:
        assert e["reason"] in ("slow", "stuck", "handover")
        assert (e["from"], e["to"], e["action"]) not in edges  # dropped, not kept
    assert main(["graph", f"{UNREAL}/slow_robots.swarm", "--what", "dfts", "--pruned"]) == 0
    dot = capsys.readouterr().out
    assert "(pruned: slow)" in dot and "style=dashed" in dot
    assert main(["graph", f"{UNREAL}/slow_robots.swarm", "--what", "dfts"]) == 0
    assert "pruned" not in capsys.readouterr().out
    assert main(["graph", f"{UNREAL}/slow_robots.swarm", "--what", "strategy", "--pruned"]) == 2


def test_check_refuses_assumptions_the_environment_cannot_keep(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = "tests/golden/diagnostics/E610_assumptions_cannot_be_kept.swarm"
    code, doc = document(capsys, "check", path, "--format", "json")
    (found,) = doc["files"][0]["diagnostics"]
    assert code == 1 and found["code"] == "E610" and found["span"]["line"] == 21
    assert [n["span"]["line"] for n in found["notes"] if n["span"]] == [22]
    # without the liveness assumption the environment can keep the rest: no error
    text = Path(path).read_text("utf-8").replace("assume always eventually open\n", "")
    kept = tmp_path / "kept.swarm"
    kept.write_text(text, "utf-8")
    assert main(["check", str(kept)]) == 1  # now honestly unrealizable: the door stays shut
    assert "E610" not in capsys.readouterr().err


def test_check_warns_when_the_swarm_can_force_a_broken_assumption(
        capsys: pytest.CaptureFixture[str]) -> None:
    path = "tests/golden/diagnostics/W711_not_well_separated.swarm"
    assert main(["check", path]) == 0  # realizable, by keeping the door shut
    err = capsys.readouterr().err
    assert "warning[W711]" in err and "these 2 assumptions" in err
    assert main(["check", "specs/paper_case.swarm"]) == 0
    assert "W711" not in capsys.readouterr().err


@pytest.mark.parametrize("steps", ["0", "-3", "2.5", "nan", "100001"])
def test_play_steps_are_checked(capsys: pytest.CaptureFixture[str], steps: str) -> None:
    assert main(["play", "specs/paper_case.swarm", "--steps", steps]) == 2
    assert "argument --steps" in capsys.readouterr().err


def test_explain_names_the_safety_guarantee_false_at_the_start(
        capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 26: "no move the safety guarantees allow" hid that the start itself breaks a
    safety guarantee: the reason names it, its line and the atoms' values there."""
    assert main(["explain", f"{UNREAL}/start_breaks_safety.swarm"]) == 1
    reason = capsys.readouterr().out.splitlines()[1]
    assert reason.startswith("  reason: initial state losing: at the start (0,0) line the "
                             "safety guarantee 'always (home -> column)' (line 30) is "
                             "already false: home = true, column = false")
    code, doc = document(capsys, "explain", "--format", "json",
                         f"{UNREAL}/start_breaks_safety.swarm")
    assert [s["line"] for s in doc["result"]["reason"]["lines"]] == [30]


@pytest.mark.parametrize("flag, query", [("--state", "(3,3) triangel"),
                                         ("--move", "(3,3) triangle -> (3,4) trian")])
def test_explain_query_with_an_unknown_formation(capsys: pytest.CaptureFixture[str],
                                                 flag: str, query: str) -> None:
    """Issue 26: an unknown formation was "absent (geometry)", exit code 0."""
    assert main(["explain", "specs/paper_case.swarm", flag, query]) == 2
    err = capsys.readouterr().err
    assert "has no formation 'tria" in err and "did you mean 'triangle'?" in err
    assert "specs/paper_case.swarm:46:1" in err
    code, doc = document(capsys, "explain", "--format", "json", "specs/paper_case.swarm",
                         flag, query)
    assert code == 2 and "did you mean 'triangle'?" in doc["error"]
