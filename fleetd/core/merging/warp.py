"""Resampling a robot grid onto a shared-frame grid under a rigid transform (report eq. 8)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.grid import GridSpec

if TYPE_CHECKING:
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


_TILE = 32
"""Cells per side of the tiles a warp plan visits its cells in."""


@dataclass(frozen=True, slots=True)
class WarpPlan:
    """Nearest-neighbour resampling of one robot grid onto a window of a shared-frame grid.

    The plan depends only on the two grid geometries and the frame, so it is computed once and
    reused for every merge until a map grows or the frame changes.

    Attributes
    ----------
    window : tuple of slice
        Rows and columns of the target grid the source covers.
    target_flat : (n,) int64
        Flat indices (into the window) of the cells whose centre falls inside the source, in
        ``32 x 32`` tiles (row-major within and between tiles) for locality.
    source_flat : (n,) int32
        Flat indices (into the source grid) sampled for those cells.
    shape : tuple of int
        Shape of the window.
    grid_flat : (n,) int32
        The same cells as ``target_flat``, as flat indices into the whole target grid.
    """

    window: tuple[slice, slice]
    target_flat: np.ndarray
    source_flat: np.ndarray
    shape: tuple[int, int]
    grid_flat: np.ndarray

    def apply(self, source: np.ndarray, fill: float | bool) -> np.ndarray:
        """Return the window's values sampled from ``source``; ``fill`` where it has none."""
        out = np.full(self.shape, fill, dtype=source.dtype)
        out.reshape(-1)[self.target_flat] = source.reshape(-1)[self.source_flat]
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
        ``observed[window] |= apply(source_observed, False)`` in one pass without window-sized
        temporaries.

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
        _add_observed(
            log_odds.reshape(-1),
            observed.reshape(-1),
            self.grid_flat,
            self.source_flat,
            np.ascontiguousarray(source_log_odds, dtype=np.float32).reshape(-1),
            np.ascontiguousarray(source_observed, dtype=np.bool_).reshape(-1),
        )


@numba.njit(
    "void(float32[::1], bool_[::1], int32[::1], int32[::1], float32[::1], bool_[::1])",
    cache=True,
    nogil=True,
)
def _add_observed(log_odds, observed, grid_flat, source_flat, source_log_odds, source_observed):
    # branch-free: an unobserved source cell holds log-odds 0 and adds nothing
    for i in range(grid_flat.size):
        source = source_flat[i]
        target = grid_flat[i]
        log_odds[target] += source_log_odds[source]
        observed[target] |= source_observed[source]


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
    row1 = min(target_spec.height, math.ceil((y_max - target_spec.origin_y) / res))
    col1 = min(target_spec.width, math.ceil((x_max - target_spec.origin_x) / res))
    shape = (max(0, row1 - row0), max(0, col1 - col0))
    window = (slice(row0, row0 + shape[0]), slice(col0, col0 + shape[1]))
    rows, cols = np.indices(shape)
    x, y = target_spec.cell_to_world(rows + row0, cols + col0)
    cos_t, sin_t = math.cos(frame.theta), math.sin(frame.theta)
    dx, dy = x - frame.x, y - frame.y
    source_rows, source_cols = source_spec.world_to_cell(
        cos_t * dx + sin_t * dy, -sin_t * dx + cos_t * dy
    )
    inside = source_spec.contains(source_rows, source_cols).reshape(-1)
    target_flat = np.flatnonzero(inside)
    source_flat = (source_rows.reshape(-1) * source_spec.width + source_cols.reshape(-1))[inside]
    grid_rows, grid_cols = np.divmod(target_flat, max(shape[1], 1))
    grid_flat = (grid_rows + row0) * target_spec.width + (grid_cols + col0)
    # Visit the cells tile by tile: under a rotation, a target row reads a slanted line of
    # the source, one cache line per cell; inside a small tile both sides stay in cache.
    tiles_per_row = -(-max(shape[1], 1) // _TILE)
    order = np.argsort((grid_rows // _TILE) * tiles_per_row + grid_cols // _TILE, kind="stable")
    target_flat, source_flat, grid_flat = target_flat[order], source_flat[order], grid_flat[order]
    return WarpPlan(
        window,
        target_flat,
        np.ascontiguousarray(source_flat, dtype=np.int32),
        shape,
        np.ascontiguousarray(grid_flat, dtype=np.int32),
    )


def warp_into(
    source: np.ndarray, source_spec: GridSpec, frame: Pose2D, target_spec: GridSpec, fill: float
) -> tuple[tuple[slice, slice], np.ndarray]:
    """Resample ``source`` (in its own frame) onto the cells of ``target_spec`` (shared frame).

    Returns
    -------
    window : tuple of slice
        The rows and columns of the target grid the result covers.
    values : array
        Nearest-neighbour samples of ``source`` for the window's cells, ``fill`` elsewhere.
    """
    plan = plan_warp(source_spec, frame, target_spec)
    return plan.window, plan.apply(source, fill)
