"""`swarmspec check` and `swarmspec graph`: output, exit codes, stable JSON."""

from __future__ import annotations

import json

import pytest

from swarmspec.cli import main


def test_check_paper_case_realizable(capsys):
    assert main(["check", "specs/paper_case.swarm"]) == 0
    out = capsys.readouterr().out
    assert "specs/paper_case.swarm: realizable (omega back end)" in out
    # 18 free cells x 3 formations, less the `only` rules; 208 geometric edges, less the 13
    # triangle -> vertical switches the QP cannot carry out (robot 1 must pass between 2 and 3)
    assert "transition system: 44 states, 195 edges" in out
    assert "13 geometrically possible moves dropped" in out
    assert "strategy: 35 nodes" in out
    assert "omega solve" in out


@pytest.mark.parametrize("name, line, text", [
    ("walled_goal", 32, "guarantee always eventually goal"),
    ("forbidden_formation", 34, "guarantee always eventually (goal & triangle)"),
    ("battery_drain", 38, "guarantee always eventually (goal & battery)"),
])
def test_check_unrealizable_names_culprit(capsys, name, line, text):
    path = f"specs/unrealizable/{name}.swarm"
    assert main(["check", path]) == 1
    out = capsys.readouterr().out
    assert f"{path}: unrealizable" in out
    assert "a liveness guarantee below cannot be met" in out
    assert f"    {path}:{line}:1: {text}\n" in out


def test_check_json(capsys):
    assert main(["check", "--format", "json", "specs/unrealizable/walled_goal.swarm"]) == 1
    document = json.loads(capsys.readouterr().out)  # one document (tests/test_cli_json.py)
    report = document["result"]
    assert document["exit_code"] == 1 and report["realizable"] is False
    assert report["explanation"]["kind"] == "liveness"
    assert report["explanation"]["core"] == [{
        "file": "specs/unrealizable/walled_goal.swarm", "line": 32, "column": 1,
        "text": "always eventually goal"}]


def test_check_tulip_backend(capsys):
    assert main(["check", "--backend", "tulip", "specs/paper_case.swarm"]) == 0
    assert "realizable (tulip back end)" in capsys.readouterr().out


def test_check_missing_file(capsys):
    assert main(["check", "no/such/file.swarm"]) == 2


def test_graph_dfts_json_is_stable(capsys):
    assert main(["graph", "specs/paper_case.swarm", "--what", "dfts", "--format", "json"]) == 0
    first = capsys.readouterr().out
    assert main(["graph", "specs/paper_case.swarm", "--what", "dfts", "--format", "json"]) == 0
    assert capsys.readouterr().out == first
    data = json.loads(first)["result"]["graph"]
    assert data["kind"] == "dfts" and len(data["states"]) == 44 and len(data["edges"]) == 195
    assert data["states"][0] == {"id": 0, "cell": [0, 0], "formation": "horizon",
                                 "center": [0.5, 0.5], "labels": ["home", "horizon"]}


def test_graph_strategy_dot(capsys, tmp_path):
    out = tmp_path / "s.dot"
    assert main(["graph", "specs/paper_case.swarm", "--what", "strategy", "-o", str(out)]) == 0
    text = out.read_text()
    assert text.startswith('digraph "strategy paper_case" {')
    assert 'n0 [label="0: (0,0) vertical\\nbattery=True\\ngoal 0", peripheries=2];' in text


def test_graph_strategy_of_unrealizable(capsys):
    assert main(["graph", "specs/unrealizable/walled_goal.swarm", "--what", "strategy"]) == 1
