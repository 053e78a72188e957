"""Resampling robot grids onto a shared-frame grid under rigid transforms (report eq. 8).

A target cell samples the source cell under its centre (nearest neighbour). The source
coordinates of a target cell are affine in its row and column, so a :class:`WarpPlan` holds
them in 32.32 fixed point: stepping along a row adds a constant, and every consumer (the
vectorised :meth:`WarpPlan.apply`, the compiled adds) lands on exactly the same cells.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.grid import GridSpec
from fleetd.core.parallel import parallel_map, workers

if TYPE_CHECKING:
    from collections.abc import Sequence

    from fleetd.core.geometry import Pose2D


def transformed_bounds(spec: GridSpec, frame: Pose2D) -> tuple[float, float, float, float]:
    """World ``(x_min, x_max, y_min, y_max)`` (m) of a grid's corners after a rigid transform."""
    x_min, x_max, y_min, y_max = spec.extent
    corners = np.array([[x_min, y_min], [x_max, y_min], [x_min, y_max], [x_max, y_max]])
    moved = frame.transform_points(corners)
    return (
        float(moved[:, 0].min()),
        float(moved[:, 0].max()),
        float(moved[:, 1].min()),
        float(moved[:, 1].max()),
    )


def covering_spec(bounds: list[tuple[float, float, float, float]], resolution: float) -> GridSpec:
    """The smallest grid aligned to multiples of ``resolution`` that covers every bounds box."""
    x_min = math.floor(min(b[0] for b in bounds) / resolution) * resolution
    y_min = math.floor(min(b[2] for b in bounds) / resolution) * resolution
    x_max = max(b[1] for b in bounds)
    y_max = max(b[3] for b in bounds)
    width = max(1, math.ceil((x_max - x_min) / resolution - 1e-9))
    height = max(1, math.ceil((y_max - y_min) / resolution - 1e-9))
    return GridSpec(resolution, x_min, y_min, width, height)


_FRACTION_BITS = 32
"""Fractional bits of the fixed-point source coordinates."""

_TILE = 64
"""Rows of the fused grid built at a time (they stay in cache while every map is added), and
cells per side of the tiles a map is added in (the source cells under a tile stay in cache)."""

_PARAMETERS = 12
"""Entries of a plan's parameter row (see :meth:`WarpPlan.parameters`)."""


@dataclass(frozen=True, slots=True)
class WarpPlan:
    """Nearest-neighbour resampling of one robot grid onto a window of a shared-frame grid.

    A plan is a dozen numbers (no per-cell arrays), so it is made afresh for every merge.

    Attributes
    ----------
    window : tuple of slice
        Rows and columns of the target grid the source can cover.
    source_shape : tuple of int
        ``(height, width)`` of the source grid.
    origin_uv : tuple of int
        Source ``(column, row)`` coordinates, in cells, of the centre of the window's first
        cell, in 32.32 fixed point.
    step_column : tuple of int
        Change of the source ``(column, row)`` coordinates per target column (fixed point).
    step_row : tuple of int
        Change of the source ``(column, row)`` coordinates per target row (fixed point).
    """

    window: tuple[slice, slice]
    source_shape: tuple[int, int]
    origin_uv: tuple[int, int]
    step_column: tuple[int, int]
    step_row: tuple[int, int]

    @property
    def shape(self) -> tuple[int, int]:
        """Shape of the window."""
        rows, cols = self.window
        return (rows.stop - rows.start, cols.stop - cols.start)

    def parameters(self) -> np.ndarray:
        """The plan as the kernels' int64 row: window bounds, fixed-point affine, source shape."""
        rows, cols = self.window
        return np.array(
            [
                rows.start,
                rows.stop,
                cols.start,
                cols.stop,
                *self.origin_uv,
                *self.step_column,
                *self.step_row,
                *self.source_shape,
            ],
            dtype=np.int64,
        )

    def source_cells(self) -> tuple[np.ndarray, np.ndarray]:
        """Flat window indices of the cells the source covers, and the source cells they sample.

        Returns
        -------
        target_flat : (n,) int64
            Flat indices into the window.
        source_flat : (n,) int64
            Flat indices into the source grid.
        """
        rows, cols = np.indices(self.shape, dtype=np.int64)
        u = self.origin_uv[0] + cols * self.step_column[0] + rows * self.step_row[0]
        v = self.origin_uv[1] + cols * self.step_column[1] + rows * self.step_row[1]
        source_cols, source_rows = (u >> _FRACTION_BITS).ravel(), (v >> _FRACTION_BITS).ravel()
        height, width = self.source_shape
        inside = (
            (source_cols >= 0) & (source_cols < width) & (source_rows >= 0) & (source_rows < height)
        )
        target_flat = np.flatnonzero(inside)
        return target_flat, source_rows[inside] * width + source_cols[inside]

    def apply(self, source: np.ndarray, fill: float | bool) -> np.ndarray:
        """Return the window's values sampled from ``source``; ``fill`` where it has none."""
        out = np.full(self.shape, fill, dtype=source.dtype)
        target_flat, source_flat = self.source_cells()
        out.reshape(-1)[target_flat] = source.reshape(-1)[source_flat]
        return out

    def add_into(
        self,
        log_odds: np.ndarray,
        observed: np.ndarray,
        source_log_odds: np.ndarray,
        source_observed: np.ndarray,
    ) -> None:
        """Add a source map's log-odds into a target grid and mark its observed cells there.

        Equivalent to ``log_odds[window] += apply(source_log_odds, 0)`` and
        ``observed[window] |= apply(source_observed, False)`` without window-sized temporaries.

        Parameters
        ----------
        log_odds : (H, W) float32
            The target grid's log-odds (C-contiguous), updated in place.
        observed : (H, W) bool
            The target grid's observed mask (C-contiguous), updated in place.
        source_log_odds : (h, w) float32
            The source map's log-odds.
        source_observed : (h, w) bool
            The source map's observed mask.
        """
        rows, cols = self.window
        _add_block(
            log_odds.reshape(-1),
            observed.reshape(-1).view(np.uint8),
            log_odds.shape[1],
            rows.start,
            rows.stop,
            cols.start,
            cols.stop,
            self.parameters(),
            *_flat_sources(source_log_odds, source_observed),
        )


def plan_warp(source_spec: GridSpec, frame: Pose2D, target_spec: GridSpec) -> WarpPlan:
    """Plan the resampling of a grid in a robot frame onto a shared-frame grid.

    Parameters
    ----------
    source_spec : GridSpec
        The robot grid's geometry in its own frame.
    frame : Pose2D
        Pose of the robot frame in the shared frame.
    target_spec : GridSpec
        The shared-frame grid (same resolution).
    """
    res = target_spec.resolution
    x_min, x_max, y_min, y_max = transformed_bounds(source_spec, frame)
    row0 = max(0, math.floor((y_min - target_spec.origin_y) / res))
    col0 = max(0, math.floor((x_min - target_spec.origin_x) / res))
    row1 = max(row0, min(target_spec.height, math.ceil((y_max - target_spec.origin_y) / res)))
    col1 = max(col0, min(target_spec.width, math.ceil((x_max - target_spec.origin_x) / res)))
    x, y = target_spec.cell_to_world(row0, col0)
    cos_t, sin_t = math.cos(frame.theta), math.sin(frame.theta)
    dx, dy = float(x) - frame.x, float(y) - frame.y
    u = (cos_t * dx + sin_t * dy - source_spec.origin_x) / res
    v = (-sin_t * dx + cos_t * dy - source_spec.origin_y) / res
    return WarpPlan(
        window=(slice(row0, row1), slice(col0, col1)),
        source_shape=source_spec.shape,
        origin_uv=(_fixed(u), _fixed(v)),
        step_column=(_fixed(cos_t), _fixed(-sin_t)),
        step_row=(_fixed(sin_t), _fixed(cos_t)),
    )


def fuse_warped(
    plans: Sequence[WarpPlan],
    sources: Sequence[tuple[np.ndarray, np.ndarray]],
    shape: tuple[int, int],
    l_min: float,
    l_max: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Sum warped log-odds and OR warped observed masks of several maps, clamped.

    The fused grid is built ``_TILE`` rows at a time, every map added into them while they are
    in cache, in row bands on the kernel threads (the same result as in one thread).

    Parameters
    ----------
    plans : sequence of WarpPlan
        One plan per source, onto a grid of ``shape``.
    sources : sequence of (log_odds, observed)
        Each source map's float32 log-odds and bool observed mask.
    shape : tuple of int
        ``(H, W)`` of the fused grid.
    l_min, l_max : float
        Clamping bounds of the fused log-odds.

    Returns
    -------
    log_odds : (H, W) float32
    observed : (H, W) bool
    """
    log_odds = np.empty(shape, dtype=np.float32)
    observed = np.empty(shape, dtype=bool)
    table = (
        np.stack([plan.parameters() for plan in plans])
        if plans
        else np.zeros((0, _PARAMETERS), dtype=np.int64)
    )
    # tuples, not numba typed lists: a typed list compiles its methods anew in every process
    # (half a second at the first merge); a tuple signature is compiled once and cached
    flat = [_flat_sources(*pair) for pair in sources] or [
        (np.zeros(0, dtype=np.float32), np.zeros(0, dtype=np.uint8))
    ]
    source_log_odds = tuple(pair[0] for pair in flat)
    source_observed = tuple(pair[1] for pair in flat)
    height, width = shape
    tile_rows = -(-height // _TILE)
    bands = min(workers(), tile_rows)
    edges = [(tile_rows * k // bands) * _TILE for k in range(bands)] + [height]
    target_log_odds, target_observed = log_odds.reshape(-1), observed.reshape(-1).view(np.uint8)

    def fuse_band(rows: tuple[int, int]) -> None:
        _fuse_band(
            target_log_odds,
            target_observed,
            width,
            rows[0],
            rows[1],
            table,
            source_log_odds,
            source_observed,
            np.float32(l_min),
            np.float32(l_max),
        )

    parallel_map(fuse_band, itertools.pairwise(edges))
    return log_odds, observed


def _fixed(value: float) -> int:
    return round(value * (1 << _FRACTION_BITS))


def _flat_sources(log_odds: np.ndarray, observed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (
        np.ascontiguousarray(log_odds, dtype=np.float32).reshape(-1),
        np.ascontiguousarray(observed, dtype=np.bool_).reshape(-1).view(np.uint8),
    )


@numba.njit(cache=True, nogil=True)
def _add_block(
    log_odds, observed, width, row_start, row_stop, col_start, col_stop, plan, src_lo, src_obs
):
    """Add the plan's samples into target rows/cols ``[start, stop)`` (inside its window)."""
    row0, col0 = plan[0], plan[2]
    u0, v0, du_col, dv_col, du_row, dv_row = plan[4], plan[5], plan[6], plan[7], plan[8], plan[9]
    source_height, source_width = plan[10], plan[11]
    u_stop = source_width << _FRACTION_BITS
    v_stop = source_height << _FRACTION_BITS
    index = np.empty(_TILE, dtype=np.uint64)
    for tile_row in range(row_start, row_stop, _TILE):
        for tile_col in range(col_start, col_stop, _TILE):
            cols = min(_TILE, col_stop - tile_col)
            for row in range(tile_row, min(tile_row + _TILE, row_stop)):
                u = u0 + (row - row0) * du_row + (tile_col - col0) * du_col
                v = v0 + (row - row0) * dv_row + (tile_col - col0) * dv_col
                first, last = _span(u, du_col, u_stop, 0, cols)
                first, last = _span(v, dv_col, v_stop, first, last)
                base = row * width + tile_col
                # views and unsigned indices: no negative-index wraparound in the inner loop
                target = log_odds[base + first : base + last]
                target_observed = observed[base + first : base + last]
                u += first * du_col
                v += first * dv_col
                count = target.size
                for j in range(count):
                    index[j] = ((v + j * dv_col) >> _FRACTION_BITS) * source_width + (
                        (u + j * du_col) >> _FRACTION_BITS
                    )
                for j in range(count):
                    target[j] += src_lo[index[j]]
                for j in range(count):
                    target_observed[j] |= src_obs[index[j]]


@numba.njit(cache=True, nogil=True)
def _span(start, step, stop, first, last):
    """Narrow ``[first, last)`` to the integers j with ``0 <= start + j * step < stop``."""
    if step == 0:
        if start < 0 or start >= stop:
            return first, first
        return first, last
    if step > 0:
        low = -(start // step)  # ceil(-start / step)
        high = (stop - 1 - start) // step + 1
    else:
        low = (start - stop) // -step + 1  # start + j*step <= stop - 1
        high = start // -step + 1  # start + j*step >= 0
    first = max(first, low)
    last = max(first, min(last, high))
    return first, last


@numba.njit(cache=True, nogil=True)
def _fuse_band(log_odds, observed, width, row_start, row_stop, table, sources_lo, sources_obs,
               l_min, l_max):  # fmt: skip
    """Fuse target rows ``[row_start, row_stop)``, ``_TILE`` rows at a time (they stay in
    cache while every map is added): zero them, add every map, clamp."""
    for chunk_start in range(row_start, row_stop, _TILE):
        chunk_stop = min(chunk_start + _TILE, row_stop)
        log_odds[chunk_start * width : chunk_stop * width] = 0.0
        observed[chunk_start * width : chunk_stop * width] = 0
        for m in range(table.shape[0]):
            plan = table[m]
            rows0, rows1 = max(chunk_start, plan[0]), min(chunk_stop, plan[1])
            if rows0 < rows1 and plan[2] < plan[3]:
                _add_block(log_odds, observed, width, rows0, rows1, plan[2], plan[3], plan,
                           sources_lo[m], sources_obs[m])  # fmt: skip
        chunk = log_odds[chunk_start * width : chunk_stop * width]
        for index in range(chunk.size):
            value = chunk[index]
            chunk[index] = l_min if value < l_min else (l_max if value > l_max else value)
