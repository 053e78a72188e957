"""The one place where world coordinates and grid cells are converted.

Grids are indexed ``[row, col]``. Row 0 is the row at the grid origin (the lowest y), as in
nav_msgs/OccupancyGrid; columns grow with x and rows grow with y. Image files (PGM/PNG) store the
top row first, so readers and writers flip vertically at the file boundary only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class GridSpec:
    """Geometry of a 2-D grid.

    Attributes
    ----------
    resolution : float
        Cell edge length, m/cell.
    origin_x, origin_y : float
        World coordinates (m) of the outer corner of cell ``[0, 0]`` (its lowest x and y).
    width, height : int
        Number of columns and rows.
    """

    resolution: float
    origin_x: float
    origin_y: float
    width: int
    height: int

    @property
    def shape(self) -> tuple[int, int]:
        """``(height, width)``, the numpy shape of a grid with this spec."""
        return (self.height, self.width)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """``(x_min, x_max, y_min, y_max)`` in metres."""
        return (
            self.origin_x,
            self.origin_x + self.width * self.resolution,
            self.origin_y,
            self.origin_y + self.height * self.resolution,
        )

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Return ``(row, col)`` integer indices of the cells containing world points.

        Indices are not clipped; use :meth:`contains` to test them. Scalars give ``np.int64``
        scalars, arrays ``int64`` arrays. Compiled kernels use
        :func:`fleetd.core.grid_kernels.cell_of`, the same arithmetic.
        """
        if _finite_scalars(x, y):
            # the array path's arithmetic, without numpy's per-call cost (it dominated the
            # many single-point lookups of a control cycle)
            col = math.floor((x - self.origin_x) / self.resolution)
            row = math.floor((y - self.origin_y) / self.resolution)
            return np.int64(row), np.int64(col)
        col = np.floor((np.asarray(x) - self.origin_x) / self.resolution).astype(np.int64)
        row = np.floor((np.asarray(y) - self.origin_y) / self.resolution).astype(np.int64)
        return row, col

    def cell_to_world(self, row: np.ndarray | float, col: np.ndarray | float) -> tuple:
        """Return ``(x, y)`` world coordinates (m) of cell centres."""
        x = self.origin_x + (np.asarray(col) + 0.5) * self.resolution
        y = self.origin_y + (np.asarray(row) + 0.5) * self.resolution
        return x, y

    def contains(self, row: np.ndarray | int, col: np.ndarray | int) -> np.ndarray | bool:
        """True where ``(row, col)`` lies inside the grid."""
        if type(row) in _INTEGER_TYPES and type(col) in _INTEGER_TYPES:
            return np.bool_(0 <= row < self.height and 0 <= col < self.width)
        row, col = np.asarray(row), np.asarray(col)
        return (row >= 0) & (row < self.height) & (col >= 0) & (col < self.width)

    def contains_point(self, x: float, y: float) -> bool:
        """True when the world point (m) lies inside the grid."""
        row, col = self.world_to_cell(x, y)
        return bool(self.contains(row, col))


_INTEGER_TYPES = frozenset({int, np.int64, np.int32})
_SCALAR_TYPES = _INTEGER_TYPES | {float, np.float64, np.float32}


def _finite_scalars(x: object, y: object) -> bool:
    """Whether ``x`` and ``y`` are both finite scalars of the common numeric types."""
    return (
        type(x) in _SCALAR_TYPES
        and type(y) in _SCALAR_TYPES
        and math.isfinite(x)  # type: ignore[arg-type]
        and math.isfinite(y)  # type: ignore[arg-type]
    )
