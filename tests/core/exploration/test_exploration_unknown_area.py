"""Square-window counts of unknown cells from a summed-area table, against brute force."""

from __future__ import annotations

import numpy as np

from fleetd.core.exploration.unknown_area import (
    claimed_area_gains,
    overlap_counts,
    summed_area,
    window_counts,
)


def _brute_window(mask, row, col, half):
    return int(mask[max(row - half, 0) : row + half + 1, max(col - half, 0) : col + half + 1].sum())


def test_window_and_overlap_counts_match_brute_force_at_edges_too():
    rng = np.random.default_rng(3)
    mask = rng.random((37, 53)) < 0.4
    table = summed_area(mask)
    cells = np.array([[0, 0], [5, 50], [36, 52], [18, 20], [2, 30]])
    half = 4
    expected = [_brute_window(mask, r, c, half) for r, c in cells]
    assert window_counts(table, cells, half).tolist() == expected
    others = np.array([[3, 2], [20, 22], [30, 50]])
    shared = overlap_counts(table, cells, others, half)
    for i, (r, c) in enumerate(cells):
        for j, (r2, c2) in enumerate(others):
            both = np.zeros_like(mask)
            both[max(r - half, 0) : r + half + 1, max(c - half, 0) : c + half + 1] = True
            window = np.zeros_like(mask)
            window[max(r2 - half, 0) : r2 + half + 1, max(c2 - half, 0) : c2 + half + 1] = True
            assert shared[i, j] == int((mask & both & window).sum())


def test_space_beyond_the_grid_counts_as_unknown():
    # a fully known 20 x 20 grid at 0.1 m: a goal in the corner sees 16 of its 25 window cells
    # outside the grid, a goal in the middle sees none; the map has not grown that far yet
    known = np.zeros((20, 20), dtype=bool)
    goals = np.array([[0, 0], [10, 10], [19, 10]])
    gains = claimed_area_gains(known, 0.1, goals, 0.2, robots=2, claims={})
    assert gains.shape == (2, 3)
    assert np.allclose(gains[0], [0.16, 0.0, 0.10])
    # a claim on the corner takes the shared outside area off the other robot's gain only
    claimed = claimed_area_gains(known, 0.1, goals, 0.2, robots=2, claims={1: (0, 1)})
    assert np.allclose(claimed[1], gains[1])
    assert claimed[0, 0] < gains[0, 0]
