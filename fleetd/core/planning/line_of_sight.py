"""Exact line-of-sight on a grid: does a straight segment stay in passable cells?

A segment is clear when every cell its points lie in is passable, with the corner rule of
:mod:`fleetd.core.planning.gridsearch`: where the segment passes exactly through a grid vertex
(moving diagonally from one cell to the next), both cells beside that vertex must be passable
too, so no segment slips between two diagonally touching walls. The test walks the cells the
segment crosses (Amanatides & Woo's traversal), so no sampling step can miss a wall corner.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numba
import numpy as np

if TYPE_CHECKING:
    from fleetd.core.grid import GridSpec

_VERTEX_EPS = 1e-9
"""Crossings closer than this (in units of the segment length) count as one vertex."""


@numba.njit(cache=True, nogil=True)
def segment_clear_cells(passable: np.ndarray, u0: float, v0: float, u1: float, v1: float) -> bool:
    """Whether the segment from ``(u0, v0)`` to ``(u1, v1)`` stays in passable cells.

    Parameters
    ----------
    passable : (H, W) bool
        Cells a robot centre may occupy; everything outside the grid is impassable.
    u0, v0, u1, v1 : float
        End points in cell units: ``u`` is the column coordinate ``(x - origin_x) / resolution``,
        ``v`` the row coordinate ``(y - origin_y) / resolution``.

    Returns
    -------
    bool
    """
    height, width = passable.shape
    col, row = int(np.floor(u0)), int(np.floor(v0))
    end_col, end_row = int(np.floor(u1)), int(np.floor(v1))
    if not (0 <= row < height and 0 <= col < width and passable[row, col]):
        return False
    du, dv = u1 - u0, v1 - v0
    step_col = 1 if du > 0 else -1
    step_row = 1 if dv > 0 else -1
    inf = np.inf
    # parameter t (0..1 along the segment) of the next vertical / horizontal grid line
    if du != 0.0:
        next_u = col + 1.0 if du > 0 else float(col)
        t_col, dt_col = (next_u - u0) / du, 1.0 / abs(du)
    else:
        t_col, dt_col = inf, inf
    if dv != 0.0:
        next_v = row + 1.0 if dv > 0 else float(row)
        t_row, dt_row = (next_v - v0) / dv, 1.0 / abs(dv)
    else:
        t_row, dt_row = inf, inf
    for _ in range(abs(end_col - col) + abs(end_row - row) + 2):
        if row == end_row and col == end_col:
            return True
        if abs(t_col - t_row) <= _VERTEX_EPS:
            if t_col > 1.0:
                return True
            # through a vertex: the two cells beside it must be passable as well
            for check_row, check_col in ((row, col + step_col), (row + step_row, col)):
                if not (0 <= check_row < height and 0 <= check_col < width):
                    return False
                if not passable[check_row, check_col]:
                    return False
            col += step_col
            row += step_row
            t_col += dt_col
            t_row += dt_row
        elif t_col < t_row:
            if t_col > 1.0:
                return True
            col += step_col
            t_col += dt_col
        else:
            if t_row > 1.0:
                return True
            row += step_row
            t_row += dt_row
        if not (0 <= row < height and 0 <= col < width and passable[row, col]):
            return False
    return True


@numba.njit(cache=True, nogil=True)
def polyline_clear_cells(passable: np.ndarray, points_uv: np.ndarray) -> bool:
    """Whether every segment of a polyline (``(N, 2)`` float64, cell units) is clear."""
    for index in range(len(points_uv) - 1):
        if not segment_clear_cells(
            passable,
            points_uv[index, 0],
            points_uv[index, 1],
            points_uv[index + 1, 0],
            points_uv[index + 1, 1],
        ):
            return False
    return True


def polyline_clear(passable: np.ndarray, spec: GridSpec, points_xy: np.ndarray) -> bool:
    """Whether a world-frame polyline stays in passable cells, by the rule of this module.

    Parameters
    ----------
    passable : (H, W) bool
        Cells a robot centre may occupy (e.g. :meth:`Costmap.passable`).
    spec : GridSpec
        Geometry of ``passable``.
    points_xy : (N, 2) float, m
        World vertices; a single vertex is clear when its cell is passable.

    Returns
    -------
    bool
    """
    points_xy = np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)
    if passable.shape != spec.shape:
        raise ValueError(f"passable has shape {passable.shape}, spec says {spec.shape}")
    points_uv = np.column_stack(
        [
            (points_xy[:, 0] - spec.origin_x) / spec.resolution,
            (points_xy[:, 1] - spec.origin_y) / spec.resolution,
        ]
    )
    if len(points_uv) == 1:
        points_uv = np.vstack([points_uv, points_uv])
    return bool(polyline_clear_cells(np.ascontiguousarray(passable, dtype=np.bool_), points_uv))
