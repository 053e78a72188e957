"""Decompose solid cells into few axis-aligned boxes, for building static walls in PyBullet."""

from __future__ import annotations

import numpy as np
from scipy import ndimage

SURFACE_DEPTH_CELLS = 2
"""With ``surface_only``, solid cells up to this many 8-neighbour steps from free are built."""


def surface_cells(solid: np.ndarray, depth_cells: int = SURFACE_DEPTH_CELLS) -> np.ndarray:
    """Solid cells within ``depth_cells`` steps (8-neighbourhood) of a non-solid cell.

    Parameters
    ----------
    solid : (H, W) bool
        Cells to be solid.
    depth_cells : int
        Depth of the shell kept, cells.

    Returns
    -------
    (H, W) bool
        The shell; all False when ``solid`` has no non-solid cell.
    """
    solid = np.asarray(solid, dtype=bool)
    near_open = ndimage.binary_dilation(
        ~solid, structure=np.ones((3, 3), dtype=bool), iterations=depth_cells
    )
    return solid & near_open


def _row_runs(mask: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximal horizontal runs of True: ``(row, col0, col1)`` int64 arrays, row-major order."""
    padded = np.zeros((mask.shape[0], mask.shape[1] + 2), dtype=np.int8)
    padded[:, 1:-1] = mask
    step = np.diff(padded, axis=1)
    start_rows, start_cols = np.nonzero(step == 1)
    _end_rows, end_cols = np.nonzero(step == -1)
    return start_rows, start_cols, end_cols


def _merge_runs(mask: np.ndarray) -> np.ndarray:
    """Row runs merged with identical runs of consecutive rows: (K, 4) ``[r0, c0, r1, c1)``."""
    rows, col0, col1 = _row_runs(mask)
    if rows.size == 0:
        return np.zeros((0, 4), dtype=np.int64)
    order = np.lexsort((rows, col1, col0))
    rows, col0, col1 = rows[order], col0[order], col1[order]
    continues = np.zeros(rows.size, dtype=bool)
    continues[1:] = (col0[1:] == col0[:-1]) & (col1[1:] == col1[:-1]) & (rows[1:] == rows[:-1] + 1)
    first = np.flatnonzero(~continues)
    last = np.append(first[1:], rows.size) - 1
    return np.stack([rows[first], col0[first], rows[last] + 1, col1[first]], axis=1)


def wall_boxes(solid: np.ndarray, surface_only: bool = True) -> np.ndarray:
    """Cover the cells to be built with few disjoint half-open rectangles.

    Rows are run-length encoded with ``numpy.diff``; runs with the same column span in
    consecutive rows are merged into one box. The same is done on the transpose and the smaller
    decomposition is returned (vertical walls merge better column-wise).

    Parameters
    ----------
    solid : (H, W) bool
        Solid cells.
    surface_only : bool
        Build only the solid cells within 2 cells (8-neighbourhood) of non-solid ones, so deep
        rock and unknown margins do not become thousands of boxes; see :func:`surface_cells`.

    Returns
    -------
    (K, 4) int64
        ``[row0, col0, row1, col1)`` per box. The boxes are pairwise disjoint and their union is
        exactly the built cells, in the grid's ``[row, col]`` indexing.
    """
    solid = np.asarray(solid, dtype=bool)
    if solid.ndim != 2:
        raise ValueError(f"solid must be a 2-D bool grid, got shape {solid.shape}")
    target = surface_cells(solid) if surface_only else solid
    by_rows = _merge_runs(target)
    by_cols = _merge_runs(target.T)[:, [1, 0, 3, 2]]
    return by_rows if len(by_rows) <= len(by_cols) else by_cols
