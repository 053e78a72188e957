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


def claimed_area_gains(
    unknown_mask: np.ndarray,
    resolution: float,
    goals_rc: np.ndarray,
    radius_m: float,
    robots: int,
    claims: dict[int, tuple[int, int]],
) -> np.ndarray:
    """Unknown area around each goal for each robot, less what another robot has claimed.

    Space beyond the grid's edge is unknown too: a grid grows only as far as its robots have
    seen, and a window clipped to it would price a goal at the edge of the explored space (the
    end of a corridor, the way out to the rest of the building) below one in a corner.

    Parameters
    ----------
    unknown_mask : (H, W) bool
        Unknown cells.
    resolution : float
        Cell edge, m/cell.
    goals_rc : (G, 2) int
        Goal cells.
    radius_m : float
        Half-side of the square window, m.
    robots : int
        Number of robots (rows of the result).
    claims : dict of int to (int, int)
        Robot row -> the cell of the goal it claims; the area a goal shares with that window
        is taken off the goal's gain for every other robot.

    Returns
    -------
    (robots, G) float64
        Gains, m^2, never negative.
    """
    half = max(1, round(radius_m / resolution))
    table = summed_area(np.pad(unknown_mask, half, constant_values=True))
    goals_rc = np.asarray(goals_rc, dtype=np.int64).reshape(-1, 2) + half
    cell_area = resolution**2
    area = window_counts(table, goals_rc, half).astype(np.float64) * cell_area
    gains = np.tile(area, (robots, 1))
    if not claims:
        return gains
    claimed_rc = np.array(list(claims.values()), dtype=np.int64).reshape(-1, 2) + half
    shared = overlap_counts(table, goals_rc, claimed_rc, half) * cell_area
    for column, owner in enumerate(claims):
        others = np.arange(robots) != owner
        gains[others] -= shared[:, column]
    return np.maximum(gains, 0.0)
