"""Exact capsule / square geometry and the per-formation stencils."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from swarmspec.abstraction import geometry as geo


def test_point_box_distance() -> None:
    assert geo.point_box_distance((0.5, 0.5), (0, 0), (1, 1)) == 0.0
    assert geo.point_box_distance((2.0, 0.5), (0, 0), (1, 1)) == 1.0
    assert math.isclose(geo.point_box_distance((2.0, 2.0), (0, 0), (1, 1)), math.sqrt(2))


def test_segment_crossing_box_has_distance_zero() -> None:
    assert geo.segment_box_distance((-1, 0.5), (2, 0.5), (0, 0), (1, 1)) == 0.0
    assert geo.segment_box_distance((-1, 2), (2, 2), (0, 0), (1, 1)) == 1.0


def test_diagonal_segment_passing_a_corner() -> None:
    d = geo.segment_box_distance((0, 2), (2, 0), (0, 0), (0.5, 0.5))
    assert math.isclose(d, math.sqrt(2) - math.sqrt(0.5))


def test_touching_is_allowed_overlap_is_not() -> None:
    lo, hi = (0.5, -0.5), (1.5, 0.5)  # the east neighbour of the cell centred at 0
    assert not geo.capsule_overlaps_box((0.45, 0), (0.45, 0), 0.05, lo, hi)
    assert geo.capsule_overlaps_box((0.46, 0), (0.46, 0), 0.05, lo, hi)


def test_stencil_of_a_disc_at_the_centre_is_one_cell() -> None:
    assert geo.stencil([((0, 0), (0, 0))], 0.1, 1.0) == {(0, 0)}


def test_line_formation_reaches_both_neighbours() -> None:
    offsets = [(-0.5, 0), (0, 0), (0.5, 0)]
    assert geo.stencil(geo.state_paths(offsets), 0.1, 1.0) == {(-1, 0), (0, 0), (1, 0)}


def test_move_stencil_covers_both_cells() -> None:
    offsets = [(-0.35, 0), (0, 0), (0.35, 0)]
    assert geo.stencil(geo.move_paths(offsets, (0, 1.0)), 0.05, 1.0) == {(0, 0), (0, 1)}


@given(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3))
def test_segment_box_distance_matches_sampling(ax: float, ay: float, bx: float, by: float) -> None:
    lo, hi = (0.0, 0.0), (1.0, 1.0)
    exact = geo.segment_box_distance((ax, ay), (bx, by), lo, hi)
    samples = min(geo.point_box_distance((ax + t * (bx - ax), ay + t * (by - ay)), lo, hi)
                  for t in (i / 400 for i in range(401)))
    assert exact <= samples + 1e-9
    assert samples - exact <= math.hypot(bx - ax, by - ay) / 400 + 1e-9
