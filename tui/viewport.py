"""The map view's window onto the shared frame: the one world <-> pixel <-> terminal-cell mapping.

The view draws the map in square *pixels*: a pixel is ``cells_per_pixel`` map cells wide when
zoomed out, or ``1 / pixels_per_cell`` of a cell when zoomed in. A terminal cell shows two
pixels stacked (the half-block ``▀``: top pixel in the foreground colour, bottom pixel in the
background colour), so a view of ``columns x rows`` terminal cells is ``columns x 2 rows``
pixels. Pixels are counted from the map's lower-left corner (``origin``), columns to the
right (+x) and pixel rows upwards (+y), REP-103; terminal rows count downwards from the top.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ZOOM_LEVELS: tuple[tuple[int, int], ...] = (
    (1, 4),
    (1, 2),
    (1, 1),
    (2, 1),
    (3, 1),
    (4, 1),
    (6, 1),
    (8, 1),
    (12, 1),
    (16, 1),
    (24, 1),
    (32, 1),
)
"""Zoom steps as ``(cells_per_pixel, pixels_per_cell)``, most magnified first."""


@dataclass(frozen=True, slots=True)
class Viewport:
    """Which pixels of the map the view shows, and how large they are.

    Attributes
    ----------
    origin_x, origin_y : float
        Shared-frame position of the map's lower-left corner, m.
    resolution : float
        Map resolution, m/cell.
    cells_per_pixel, pixels_per_cell : int
        The zoom; at least one of them is 1.
    left_px : int
        Pixel column (from the map's left edge) shown in terminal column 0.
    bottom_px : int
        Pixel row (from the map's bottom edge) shown in the lower half of the last terminal row.
    columns, rows : int
        Size of the view in terminal cells.
    """

    origin_x: float
    origin_y: float
    resolution: float
    cells_per_pixel: int
    pixels_per_cell: int
    left_px: int
    bottom_px: int
    columns: int
    rows: int

    @classmethod
    def centred_on(
        cls,
        centre_m: tuple[float, float],
        *,
        origin_m: tuple[float, float],
        resolution: float,
        zoom: tuple[int, int],
        columns: int,
        rows: int,
    ) -> Viewport:
        """The view of ``columns x rows`` terminal cells whose middle is nearest ``centre_m``."""
        cells_per_pixel, pixels_per_cell = zoom
        pixel_m = resolution * cells_per_pixel / pixels_per_cell
        left_px = round((centre_m[0] - origin_m[0]) / pixel_m - columns / 2)
        bottom_px = round((centre_m[1] - origin_m[1]) / pixel_m - rows)
        return cls(
            origin_m[0],
            origin_m[1],
            resolution,
            cells_per_pixel,
            pixels_per_cell,
            left_px,
            bottom_px,
            columns,
            rows,
        )

    @property
    def zoom(self) -> tuple[int, int]:
        """``(cells_per_pixel, pixels_per_cell)``."""
        return (self.cells_per_pixel, self.pixels_per_cell)

    @property
    def pixel_m(self) -> float:
        """Side of one pixel, m."""
        return self.resolution * self.cells_per_pixel / self.pixels_per_cell

    @property
    def pixel_rows(self) -> int:
        """Rows of pixels in the view (two per terminal row)."""
        return 2 * self.rows

    @property
    def centre_m(self) -> tuple[float, float]:
        """The shared-frame point at the middle of the view, m."""
        return (
            self.origin_x + (self.left_px + self.columns / 2) * self.pixel_m,
            self.origin_y + (self.bottom_px + self.rows) * self.pixel_m,
        )

    def world_to_pixel(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """View pixel indices of shared-frame points.

        Parameters
        ----------
        x_m, y_m : (N,) float
            Points in the shared frame, m.

        Returns
        -------
        pixel_row, pixel_col : (N,) int64
            Row from the top of the view and column from its left; may lie outside
            ``[0, pixel_rows) x [0, columns)``.
        """
        pixel_m = self.pixel_m
        map_px = np.floor((np.asarray(x_m, dtype=float) - self.origin_x) / pixel_m)
        map_py = np.floor((np.asarray(y_m, dtype=float) - self.origin_y) / pixel_m)
        pixel_col = map_px.astype(np.int64) - self.left_px
        pixel_row = self.bottom_px + self.pixel_rows - 1 - map_py.astype(np.int64)
        return pixel_row, pixel_col

    def world_to_cell(self, x_m: np.ndarray, y_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Terminal cells showing shared-frame points.

        Returns
        -------
        column, row : (N,) int64
            Terminal column from the view's left and row from its top (may be outside it).
        """
        pixel_row, pixel_col = self.world_to_pixel(x_m, y_m)
        return pixel_col, pixel_row // 2

    def cell_centre_m(self, column: np.ndarray, row: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Shared-frame centres of terminal cells (where a click there points).

        Parameters
        ----------
        column, row : (N,) int
            Terminal column from the view's left and row from its top.

        Returns
        -------
        x_m, y_m : (N,) float
            The middle of the cell: x at the middle of its pixel, y on the edge between its
            upper and lower pixel, m.
        """
        pixel_m = self.pixel_m
        column = np.asarray(column, dtype=float)
        row = np.asarray(row, dtype=float)
        x_m = self.origin_x + (self.left_px + column + 0.5) * pixel_m
        y_m = self.origin_y + (self.bottom_px + self.pixel_rows - 2.0 * row - 1.0) * pixel_m
        return x_m, y_m

    def contains_cell(self, column: int, row: int) -> bool:
        """Whether a terminal cell lies inside the view."""
        return 0 <= column < self.columns and 0 <= row < self.rows


def zoom_index_to_fit(
    extent_m: tuple[float, float], resolution: float, columns: int, rows: int
) -> int:
    """The most magnified zoom step at which an ``extent_m`` (width, height) fits the view."""
    for index, (cells_per_pixel, pixels_per_cell) in enumerate(ZOOM_LEVELS):
        pixel_m = resolution * cells_per_pixel / pixels_per_cell
        if (
            math.ceil(extent_m[0] / pixel_m) <= columns
            and math.ceil(extent_m[1] / pixel_m) <= 2 * rows
        ):
            return index
    return len(ZOOM_LEVELS) - 1
