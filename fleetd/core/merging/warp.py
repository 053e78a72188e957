"""Resampling a robot grid onto a shared-frame grid under a rigid transform (report eq. 8)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from scipy import ndimage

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


def warp_into(
    source: np.ndarray, source_spec: GridSpec, frame: Pose2D, target_spec: GridSpec, fill: float
) -> tuple[tuple[slice, slice], np.ndarray]:
    """Resample ``source`` (in its own frame) onto the cells of ``target_spec`` (shared frame).

    Parameters
    ----------
    source : (h, w) array
        The robot grid.
    source_spec : GridSpec
        Its geometry in the robot frame; same resolution as ``target_spec``.
    frame : Pose2D
        Pose of the robot frame in the shared frame.
    target_spec : GridSpec
        The shared-frame grid.
    fill : float
        Value for target cells outside the source.

    Returns
    -------
    window : tuple of slice
        The rows and columns of the target grid the result covers.
    values : array
        Nearest-neighbour samples of ``source`` for the window's cells.
    """
    res = target_spec.resolution
    x_min, x_max, y_min, y_max = transformed_bounds(source_spec, frame)
    row0 = max(0, (math.floor((y_min - target_spec.origin_y) / res)))
    col0 = max(0, (math.floor((x_min - target_spec.origin_x) / res)))
    row1 = min(target_spec.height, (math.ceil((y_max - target_spec.origin_y) / res)))
    col1 = min(target_spec.width, (math.ceil((x_max - target_spec.origin_x) / res)))
    window = (slice(row0, max(row0, row1)), slice(col0, max(col0, col1)))
    shape = (max(0, row1 - row0), max(0, col1 - col0))
    cos_t, sin_t = math.cos(frame.theta), math.sin(frame.theta)
    # world position of the window's cell (0, 0) centre, relative to the robot frame origin
    dx = target_spec.origin_x + (col0 + 0.5) * res - frame.x
    dy = target_spec.origin_y + (row0 + 0.5) * res - frame.y
    col_offset = (cos_t * dx + sin_t * dy - source_spec.origin_x) / res - 0.5
    row_offset = (-sin_t * dx + cos_t * dy - source_spec.origin_y) / res - 0.5
    if abs(sin_t) < 1e-12 and cos_t > 0:
        shift_row, shift_col = round(row_offset), round(col_offset)
        if abs(shift_row - row_offset) < 1e-6 and abs(shift_col - col_offset) < 1e-6:
            return window, _shifted_copy(source, shift_row, shift_col, shape, fill)
    matrix = np.array([[cos_t, -sin_t], [sin_t, cos_t]])
    values = ndimage.affine_transform(
        source,
        matrix,
        offset=(row_offset, col_offset),
        output_shape=shape,
        order=0,
        mode="constant",
        cval=fill,
    )
    return window, values


def _shifted_copy(
    source: np.ndarray, row_shift: int, col_shift: int, shape: tuple[int, int], fill: float
) -> np.ndarray:
    """``out[r, c] = source[r + row_shift, c + col_shift]`` where inside, else ``fill``."""
    out = np.full(shape, fill, dtype=source.dtype)
    r0, c0 = max(0, -row_shift), max(0, -col_shift)
    r1 = min(shape[0], source.shape[0] - row_shift)
    c1 = min(shape[1], source.shape[1] - col_shift)
    if r1 > r0 and c1 > c0:
        out[r0:r1, c0:c1] = source[r0 + row_shift : r1 + row_shift, c0 + col_shift : c1 + col_shift]
    return out
