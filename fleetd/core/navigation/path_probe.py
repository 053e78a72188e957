"""Path lookups of the path follower, once or twice per robot per control cycle: the nearest
path point in a window, the first path point a distance away, and whether the path ahead
crosses an obstacle's inscribed cost.

Compiled (numba) loops: in numpy each was a few array passes over the whole path, and their
call overhead was most of a control cycle's cost.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION
from fleetd.core.grid_kernels import cell_of

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap


@numba.njit(cache=True, nogil=True)
def _nearest_kernel(path, start, count, x, y):  # pragma: no cover - compiled
    best, best_distance = start, math.inf
    for i in range(start, min(start + count, path.shape[0])):
        distance = math.hypot(path[i, 0] - x, path[i, 1] - y)
        if distance < best_distance:
            best, best_distance = i, distance
    return best


@numba.njit(cache=True, nogil=True)
def _first_beyond_kernel(path, start, x, y, distance):  # pragma: no cover - compiled
    for i in range(start, path.shape[0]):
        if math.hypot(path[i, 0] - x, path[i, 1] - y) >= distance:
            return i
    return path.shape[0] - 1


@numba.njit(cache=True, nogil=True)
def _blocked_kernel(
    cost, origin_x, origin_y, resolution, unknown_traversable, path, arc, low_m, high_m
):  # pragma: no cover - compiled
    height, width = cost.shape
    for i in range(path.shape[0]):
        if arc[i] < low_m or arc[i] > high_m:
            continue
        row, col = cell_of(path[i, 0], path[i, 1], origin_x, origin_y, resolution)
        if not (0 <= row < height and 0 <= col < width):
            continue
        value = cost[row, col]
        if value >= INSCRIBED_INFLATED_OBSTACLE and not (
            unknown_traversable and value == NO_INFORMATION
        ):
            return True
    return False


def nearest_point(path: np.ndarray, start: int, count: int, x: float, y: float) -> int:
    """Index of the point of ``path[start : start + count]`` nearest to ``(x, y)`` (the first
    of equals).

    Parameters
    ----------
    path : (N, 2) float64, C-contiguous
        Path points, m.
    start, count : int
        The window searched.
    x, y : float
        The point, m.
    """
    return int(_nearest_kernel(path, int(start), int(count), float(x), float(y)))


def first_beyond(path: np.ndarray, start: int, x: float, y: float, distance_m: float) -> int:
    """Index of the first of ``path[start:]`` at least ``distance_m`` from ``(x, y)``, or of
    the last point when none is.

    Parameters are as for :func:`nearest_point`; ``start`` must index a point.
    """
    return int(_first_beyond_kernel(path, int(start), float(x), float(y), float(distance_m)))


def path_blocked(
    costmap: Costmap, path: np.ndarray, arc_m: np.ndarray, low_m: float, high_m: float
) -> bool:
    """Whether a path point with arc length in ``[low_m, high_m]`` lies in inscribed or lethal
    cost (or unknown, where unknown space is not traversable); points off the grid are skipped.

    Parameters
    ----------
    costmap : Costmap
        Costmap in the path's frame.
    path : (N, 2) float64, C-contiguous
        Path points, m.
    arc_m : (N,) float64
        Arc length at each point, m.
    low_m, high_m : float
        The stretch checked, m of arc length.
    """
    spec = costmap.spec
    return bool(
        _blocked_kernel(
            costmap.cost,
            spec.origin_x,
            spec.origin_y,
            spec.resolution,
            costmap.unknown_traversable,
            path,
            arc_m,
            float(low_m),
            float(high_m),
        )
    )
