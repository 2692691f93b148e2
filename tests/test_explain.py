"""Why a state or a move is missing from the abstraction (abstraction/explain.py)."""

from __future__ import annotations

from test_dfts import mission

from swarmspec.abstraction import explain
from swarmspec.frontend import load


def test_why_missing_names_robot_and_cell() -> None:
    m = mission()
    assert explain.why_missing(m, (2, 1), "across") == \
        "robot 0's disc at (2.50, 1.05) overlaps obstacle cell (2,0)"
    assert explain.why_missing(m, (0, 1), "along") == \
        "robot 0's disc at (0.05, 1.50) leaves the workspace"
    assert explain.why_missing(m, (1, 1), "along") is None
    assert explain.why_missing(m, (1, 0), "along") == "cell (1,0) is an obstacle"


def test_why_missing_only_rule() -> None:
    m = load("specs/contract_example.swarm").mission
    assert m is not None
    assert explain.why_missing(m, (1, 0), "vertical") == \
        "line 36: only horizon may be used in 'corridor', which contains (1,0)"


def test_why_missing_edge() -> None:
    m = load("specs/contract_example.swarm").mission
    assert m is not None
    why = explain.why_missing_edge(m, ((0, 0), "vertical"), ((2, 0), "vertical"))
    assert why is not None and why.startswith("state (2,0) vertical does not exist")
    assert explain.why_missing_edge(m, ((0, 0), "vertical"), ((0, 1), "vertical")) is None
    why = explain.why_missing_edge(m, ((0, 0), "vertical"), ((0, 1), "triangle"))
    assert why is not None and "two steps" in why
