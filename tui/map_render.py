"""The map-drawing kernel: occupancy -> pixel classes -> half-block colour pairs (numpy, no UI).

Pixel classes are small ints ordered by precedence: when pixels are merged (zoomed out),
an occupied cell wins over a free one, which wins over an unknown one, so thin walls stay
visible. Overlay classes (paths, goals) are painted over the map afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from tui.viewport import Viewport

UNKNOWN = 0
FREE = 1
OCCUPIED = 2
PATH = 3
FRONTIER_GOAL = 4
TASK_GOAL = 5
ROBOT_GOAL = 6
PIXEL_CLASSES = 7
"""Number of pixel classes (the palette's length)."""

FREE_BELOW = 25
"""Occupancy below this is free (map_server's free_thresh 0.25)."""
OCCUPIED_FROM = 65
"""Occupancy from this up is occupied (map_server's occupied_thresh 0.65); between: unknown."""

HEADING_GLYPHS = "→↗↑↖←↙↓↘"
"""Arrows by heading octant, counter-clockwise from +x (the view's y axis points up)."""


@dataclass(frozen=True, slots=True, eq=False)
class HalfBlocks:
    """The two pixels of each terminal cell.

    Attributes
    ----------
    top : (rows, columns) uint8
        Class of the upper pixel: the foreground of ``▀``.
    bottom : (rows, columns) uint8
        Class of the lower pixel: the background of ``▀``.
    """

    top: np.ndarray
    bottom: np.ndarray


def classify_cells(
    cells: np.ndarray, *, free_below: int = FREE_BELOW, occupied_from: int = OCCUPIED_FROM
) -> np.ndarray:
    """Occupancy values as pixel classes.

    Parameters
    ----------
    cells : (H, W) int8
        -1 unknown, 0..100 occupancy.
    free_below, occupied_from : int
        Thresholds: ``0 <= v < free_below`` is FREE, ``v >= occupied_from`` OCCUPIED, the
        rest (and -1) UNKNOWN.

    Returns
    -------
    (H, W) uint8
        UNKNOWN, FREE or OCCUPIED.
    """
    classes = np.full(cells.shape, UNKNOWN, dtype=np.uint8)
    classes[(cells >= 0) & (cells < free_below)] = FREE
    classes[cells >= occupied_from] = OCCUPIED
    return classes


@dataclass(frozen=True, slots=True)
class CellBox:
    """Rows ``[row_start, row_stop)`` and columns ``[col_start, col_stop)`` of a grid."""

    row_start: int
    row_stop: int
    col_start: int
    col_stop: int


def known_box(classes: np.ndarray) -> CellBox | None:
    """The smallest box holding every cell that is not UNKNOWN (None: nothing known yet).

    Parameters
    ----------
    classes : (H, W) uint8
        Pixel classes of map cells.
    """
    known = classes != UNKNOWN
    rows = np.flatnonzero(known.any(axis=1))
    if not len(rows):
        return None
    cols = np.flatnonzero(known.any(axis=0))
    return CellBox(int(rows[0]), int(rows[-1]) + 1, int(cols[0]), int(cols[-1]) + 1)


def downsample_classes(classes: np.ndarray, factor: int) -> np.ndarray:
    """Merge ``factor x factor`` blocks of cells into one pixel, the highest class winning.

    Parameters
    ----------
    classes : (H, W) uint8
        Pixel classes of map cells, row 0 at the bottom.
    factor : int
        Cells per pixel side (>= 1). Blocks are aligned to the map's lower-left corner; the
        grid is padded with UNKNOWN to a multiple of ``factor``.

    Returns
    -------
    (ceil(H / factor), ceil(W / factor)) uint8
        Row 0 still at the bottom.
    """
    if factor < 1:
        raise ValueError(f"factor must be a positive number of cells, got {factor}")
    if factor == 1:
        return classes
    height, width = classes.shape
    padded_height = -(-height // factor) * factor
    padded_width = -(-width // factor) * factor
    padded = np.full((padded_height, padded_width), UNKNOWN, dtype=np.uint8)
    padded[:height, :width] = classes
    # Separable max over strided views: 2 * factor whole-array ufunc calls. Same result as
    # padded.reshape(h, f, w, f).max(axis=(1, 3)), about ten times faster (no reduction
    # over a non-contiguous axis).
    columns = padded[:, 0::factor].copy()
    for offset in range(1, factor):
        np.maximum(columns, padded[:, offset::factor], out=columns)
    blocks = columns[0::factor].copy()
    for offset in range(1, factor):
        np.maximum(blocks, columns[offset::factor], out=blocks)
    return blocks


def view_pixels(scaled: np.ndarray, viewport: Viewport) -> np.ndarray:
    """The pixels a view shows, top row first, UNKNOWN outside the map.

    Parameters
    ----------
    scaled : (h, w) uint8
        The map's classes at the view's ``cells_per_pixel`` (from :func:`downsample_classes`),
        row 0 at the bottom; when magnifying (``pixels_per_cell > 1``) the cells' classes.
    viewport : Viewport
        The window.

    Returns
    -------
    (2 * viewport.rows, viewport.columns) uint8
        Row 0 is the top of the view.
    """
    repeat = viewport.pixels_per_cell
    # source cells covering the window (integer division floors negative indices too)
    first_row = viewport.bottom_px // repeat
    first_col = viewport.left_px // repeat
    last_row = (viewport.bottom_px + viewport.pixel_rows - 1) // repeat
    last_col = (viewport.left_px + viewport.columns - 1) // repeat
    window = _crop_padded(scaled, first_row, first_col, last_row + 1, last_col + 1)
    if repeat > 1:
        window = np.repeat(np.repeat(window, repeat, axis=0), repeat, axis=1)
        row_skip = viewport.bottom_px - first_row * repeat
        col_skip = viewport.left_px - first_col * repeat
        window = window[
            row_skip : row_skip + viewport.pixel_rows, col_skip : col_skip + viewport.columns
        ]
    return np.ascontiguousarray(window[::-1])


def _crop_padded(
    grid: np.ndarray, row_start: int, col_start: int, row_stop: int, col_stop: int
) -> np.ndarray:
    """``grid[row_start:row_stop, col_start:col_stop]`` with UNKNOWN where it lies outside."""
    window = np.full((row_stop - row_start, col_stop - col_start), UNKNOWN, dtype=np.uint8)
    height, width = grid.shape
    src_rows = slice(max(row_start, 0), min(row_stop, height))
    src_cols = slice(max(col_start, 0), min(col_stop, width))
    if src_rows.start < src_rows.stop and src_cols.start < src_cols.stop:
        window[
            src_rows.start - row_start : src_rows.stop - row_start,
            src_cols.start - col_start : src_cols.stop - col_start,
        ] = grid[src_rows, src_cols]
    return window


def half_block_pairs(pixels: np.ndarray) -> HalfBlocks:
    """Pair each terminal cell's upper and lower pixel.

    Parameters
    ----------
    pixels : (2 * rows, columns) uint8
        Top pixel row first.

    Returns
    -------
    HalfBlocks
        ``top = pixels[0::2]`` (foreground of ``▀``), ``bottom = pixels[1::2]`` (background).
    """
    if pixels.shape[0] % 2:
        raise ValueError(f"a half-block view needs an even number of pixel rows: {pixels.shape}")
    return HalfBlocks(top=pixels[0::2], bottom=pixels[1::2])


def heading_octants(theta: np.ndarray) -> np.ndarray:
    """Octant of each heading: 0 = +x (east), 2 = +y (north), counter-clockwise.

    Parameters
    ----------
    theta : (N,) float
        Headings in the shared frame, rad (any range).

    Returns
    -------
    (N,) int64
        0..7, the nearest multiple of 45 degrees.
    """
    return np.mod(np.rint(np.asarray(theta, dtype=float) / (np.pi / 4)), 8).astype(np.int64)


def heading_glyph(theta: float) -> str:
    """The arrow pointing along ``theta`` (rad), e.g. ``↑`` for pi/2."""
    return HEADING_GLYPHS[int(heading_octants(np.array([theta]))[0])]
