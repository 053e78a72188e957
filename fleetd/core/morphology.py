"""Binary erosion and dilation by a square, as shifted logical reductions.

A square structuring element is separable, so an erosion (dilation) by a ``size x size``
square is a running AND (OR) of ``size`` shifted copies along each axis. On boolean grids this
is several times faster than ``scipy.ndimage.minimum_filter``/``binary_dilation`` (which
handle arbitrary structures and dtypes) and gives the same cells.
"""

from __future__ import annotations

import numpy as np


def _square_reduce(mask: np.ndarray, size: int, reduce: np.ufunc, outside: bool) -> np.ndarray:
    if size < 1 or size % 2 == 0:
        raise ValueError(f"square size must be an odd number >= 1, got {size}")
    mask = np.asarray(mask, dtype=bool)
    if mask.ndim != 2:
        raise ValueError(f"mask must be 2-D, got shape {mask.shape}")
    if size == 1:
        return mask.copy()
    half = size // 2
    padded = np.pad(mask, half, constant_values=outside)
    height, width = mask.shape
    along_rows = padded[0:height].copy()
    for shift in range(1, size):
        reduce(along_rows, padded[shift : shift + height], out=along_rows)
    result = along_rows[:, 0:width].copy()
    for shift in range(1, size):
        reduce(result, along_rows[:, shift : shift + width], out=result)
    return result


def erode_square(mask: np.ndarray, size: int, *, outside: bool = True) -> np.ndarray:
    """Cells whose whole ``size x size`` neighbourhood is set.

    Parameters
    ----------
    mask : (H, W) bool
        Input cells.
    size : int
        Odd side of the square, cells.
    outside : bool
        Value assumed beyond the grid's edge.

    Returns
    -------
    (H, W) bool
    """
    return _square_reduce(mask, size, np.logical_and, outside)


def dilate_square(mask: np.ndarray, size: int, *, outside: bool = False) -> np.ndarray:
    """Cells with at least one set cell in their ``size x size`` neighbourhood.

    Parameters
    ----------
    mask : (H, W) bool
        Input cells.
    size : int
        Odd side of the square, cells.
    outside : bool
        Value assumed beyond the grid's edge.

    Returns
    -------
    (H, W) bool
    """
    return _square_reduce(mask, size, np.logical_or, outside)
