"""Square-window counts of unknown cells from a summed-area table, against brute force."""

from __future__ import annotations

import numpy as np

from fleetd.core.exploration.unknown_area import overlap_counts, summed_area, window_counts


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
