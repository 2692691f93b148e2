"""The DFTS: states and edges from geometry and `only` rules, speed."""

from __future__ import annotations

import time

from swarmspec.abstraction import dfts
from swarmspec.frontend import load, load_text
from swarmspec.mission import Mission

CORRIDOR = """mission corridor
workspace 5 x 3 cell 1.0
map
  # # # # #
  . . . . .
  # # # # #
end
swarm
  robots 3
  radius 0.1
  separation 0.3
  max_speed 5.0
end
formation across = (0, -0.45) (0, 0) (0, 0.45)
formation along = (-0.45, 0) (0, 0) (0.45, 0)
formation ghost = (0, -2) (0, 0) (0, 2)
start (2,1) along
guarantee always eventually true
"""


def mission(text: str = CORRIDOR) -> Mission:
    result = load_text(text, "corridor.swarm")
    assert result.ok, result.diagnostics
    assert result.mission is not None
    return result.mission


def test_paper_case_sizes() -> None:
    m = load("specs/contract_example.swarm").mission
    assert m is not None
    d = dfts.build(m)
    assert (d.num_states, d.num_edges) == (51, 257)
    assert not d.has_state((1, 0), "vertical")  # only horizon in corridor
    assert d.has_state((1, 0), "horizon")
    assert d.has_edge(((0, 0), "vertical"), ((0, 0), "horizon"))
    assert not d.has_edge(((0, 0), "vertical"), ((1, 0), "vertical"))


def test_corridor_admits_the_thin_formation_only() -> None:
    d = dfts.build(mission())
    assert [s for s in d.states() if s[1] == "across"] == []
    assert len([s for s in d.states() if s[1] == "along"]) == 3  # end cells: wall
    assert d.unusable_formations() == ("across", "ghost")


def test_switch_sweeps_between_offsets() -> None:
    # rotating a long line in place sweeps through the wall even if both ends fit
    text = CORRIDOR.replace("formation ghost = (0, -2) (0, 0) (0, 2)\n", "").replace(
        "formation across = (0, -0.45) (0, 0) (0, 0.45)",
        "formation across = (-0.3, 0.3) (0, 0) (0.3, -0.3)")
    m = mission(text)
    d = dfts.build(m)
    assert d.has_state((2, 1), "across")
    assert d.has_edge(((2, 1), "along"), ((2, 1), "across"))


def test_networkx_graph_matches_arrays() -> None:
    m = load("specs/contract_example.swarm").mission
    assert m is not None
    d = dfts.build(m)
    g = d.to_networkx()
    assert g.number_of_nodes() == d.num_states
    assert g.number_of_edges() == d.num_edges
    attrs = g.nodes[((4, 3), "triangle")]
    assert attrs["center"] == (4.5, 3.5)
    assert attrs["labels"] == ("triangle",)
    assert g.nodes[((3, 3), "triangle")]["labels"] == ("goal", "triangle")
    for u, v in g.edges:
        assert g.has_edge(v, u)  # moves and switches are reversible here


def test_large_map_builds_fast() -> None:
    rows = "\n".join("  " + " ".join("#" if (c * 7 + r * 3) % 11 == 0 else "." for c in range(256))
                     for r in range(256))
    text = f"""mission big
workspace 256 x 256 cell 1.0
map
{rows}
end
swarm
  robots 3
  radius 0.05
  separation 0.3
  max_speed 5.0
end
formation h = (-0.35, 0) (0, 0) (0.35, 0)
formation v = (0, -0.35) (0, 0) (0, 0.35)
formation t = (0, 0.3) (-0.26, -0.15) (0.26, -0.15)
start (1,1) v
guarantee always eventually true
"""
    m = mission(text)
    t = time.perf_counter()
    d = dfts.build(m)
    assert time.perf_counter() - t < 2.0
    assert d.num_states == 3 * (256 * 256 - len(m.grid.obstacles))


def test_paper_case_formations_fit_by_geometry() -> None:
    """The authors' map, no `only` rule: horizon fits every free cell, vertical (its top
    robot 0.55 m above the centroid) none under an obstacle or the top edge, the triangle
    (1.3 m square) only the two cells beside the goal."""
    m = load("specs/paper_case.swarm").mission
    assert m is not None
    d = dfts.build(m)
    free = [(c, r) for c in range(5) for r in range(5) if (c, r) not in m.grid.obstacles]
    assert {c for c, f in d.states() if f == "horizon"} == set(free)
    assert {c for c, f in d.states() if f == "vertical"} == {
        c for c in free if c[1] < 4 and (c[0], c[1] + 1) not in m.grid.obstacles}
    assert {c for c, f in d.states() if f == "triangle"} == {(3, 2), (3, 3)}
    assert d.num_states == 20 + 12 + 2
    assert d.has_edge(((0, 0), "vertical"), ((0, 0), "horizon"))
    assert d.has_edge(((4, 0), "horizon"), ((4, 0), "vertical"))
    assert d.has_edge(((3, 3), "horizon"), ((3, 3), "triangle"))
    assert not d.has_edge(((0, 0), "vertical"), ((1, 0), "vertical"))


def test_corridor_shaft_map_forces_corridor_and_shaft_formations() -> None:
    m = load("specs/corridor_shaft.swarm").mission
    assert m is not None
    d = dfts.build(m)
    assert d.num_states == 18 * 3 - 3 * 2 - 2 * 2  # free cells x formations, less `only`
    assert [f for f in m.formation_names if d.has_state((2, 0), f)] == ["horizon"]
    assert [f for f in m.formation_names if d.has_state((4, 1), f)] == ["vertical"]
    assert d.has_edge(((3, 0), "horizon"), ((4, 0), "horizon"))
    assert d.has_edge(((4, 0), "horizon"), ((4, 0), "vertical"))
    assert d.has_edge(((4, 0), "vertical"), ((4, 1), "vertical"))
    assert not d.has_state((0, 1), "vertical")  # the way up from home is blocked
