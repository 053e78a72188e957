"""How much unknown space lies around a place: square-window counts from a summed-area table."""

from __future__ import annotations

import numpy as np


def summed_area(mask: np.ndarray) -> np.ndarray:
    """Summed-area table of a (H, W) bool mask, (H + 1, W + 1) int64, with a zero border."""
    table = np.zeros((mask.shape[0] + 1, mask.shape[1] + 1), dtype=np.int64)
    np.cumsum(np.cumsum(mask, axis=0, dtype=np.int64), axis=1, out=table[1:, 1:])
    return table


def _box(table: np.ndarray, row0, col0, row1, col1) -> np.ndarray:
    """Cells set in rows [row0, row1) x cols [col0, col1), clipped to the grid (vectorised)."""
    height, width = table.shape[0] - 1, table.shape[1] - 1
    row0, row1 = np.clip(row0, 0, height), np.clip(row1, 0, height)
    col0, col1 = np.clip(col0, 0, width), np.clip(col1, 0, width)
    row1, col1 = np.maximum(row1, row0), np.maximum(col1, col0)
    return table[row1, col1] - table[row0, col1] - table[row1, col0] + table[row0, col0]


def window_counts(table: np.ndarray, cells_rc: np.ndarray, half: int) -> np.ndarray:
    """Set cells in the (2 half + 1)-cell square around each of (N, 2) cells; (N,) int64."""
    rc = np.asarray(cells_rc, dtype=np.int64).reshape(-1, 2)
    return _box(table, rc[:, 0] - half, rc[:, 1] - half, rc[:, 0] + half + 1, rc[:, 1] + half + 1)


def overlap_counts(
    table: np.ndarray, cells_rc: np.ndarray, others_rc: np.ndarray, half: int
) -> np.ndarray:
    """Set cells shared by each cell's window and each other cell's window; (N, M) int64."""
    a = np.asarray(cells_rc, dtype=np.int64).reshape(-1, 1, 2)
    b = np.asarray(others_rc, dtype=np.int64).reshape(1, -1, 2)
    row0 = np.maximum(a[..., 0], b[..., 0]) - half
    col0 = np.maximum(a[..., 1], b[..., 1]) - half
    row1 = np.minimum(a[..., 0], b[..., 0]) + half + 1
    col1 = np.minimum(a[..., 1], b[..., 1]) + half + 1
    return _box(table, row0, col0, row1, col1)
