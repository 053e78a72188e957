"""Exact grid line-of-sight: cells crossed, the corner rule, and agreement with dense sampling."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from fleetd.core.planning.line_of_sight import polyline_clear, segment_clear_cells

SPEC = GridSpec(resolution=0.1, origin_x=-1.0, origin_y=2.0, width=20, height=10)


def test_straight_and_blocked_segments() -> None:
    passable = np.ones(SPEC.shape, dtype=bool)
    assert polyline_clear(passable, SPEC, [[-0.95, 2.05], [0.95, 2.95]])
    passable[5, 10] = False
    assert not polyline_clear(passable, SPEC, [[-0.95, 2.55], [0.95, 2.55]])
    assert polyline_clear(passable, SPEC, [[-0.95, 2.45], [0.95, 2.45]])
    assert not polyline_clear(passable, SPEC, [[-0.95, 2.05], [1.5, 2.05]])  # leaves the map
    assert polyline_clear(passable, SPEC, [[-0.95, 2.05]])
    with pytest.raises(ValueError, match="passable has shape"):
        polyline_clear(passable[:5], SPEC, [[0.0, 2.5], [0.1, 2.5]])


def test_a_segment_through_a_corner_between_two_walls_is_blocked() -> None:
    passable = np.ones((4, 4), dtype=bool)
    passable[1, 2] = passable[2, 1] = False  # touching only at the vertex (2, 2)
    assert not segment_clear_cells(passable, 1.5, 1.5, 2.5, 2.5)
    assert not segment_clear_cells(passable, 0.5, 0.5, 3.5, 3.5)
    passable[2, 1] = True  # one side open: still a corner cut by astar's rule
    assert not segment_clear_cells(passable, 1.5, 1.5, 2.5, 2.5)
    assert segment_clear_cells(passable, 1.5, 1.6, 2.5, 2.6)  # misses the blocked cell


def test_agrees_with_dense_sampling_on_random_segments() -> None:
    rng = np.random.default_rng(4)
    passable = rng.random((30, 30)) > 0.08
    disagreements = 0
    for _ in range(2000):
        u0, v0, u1, v1 = rng.uniform(0, 30, 4)
        t = np.linspace(0, 1, 20000)
        cols = np.floor(u0 + t * (u1 - u0)).astype(int)
        rows = np.floor(v0 + t * (v1 - v0)).astype(int)
        sampled = bool(passable[rows, cols].all())
        exact = segment_clear_cells(passable, u0, v0, u1, v1)
        assert not (exact and not sampled), "exact check passed a segment sampling blocks"
        disagreements += exact != sampled
    assert disagreements <= 5  # sampling may miss a clipped corner; the exact test does not
