"""Costmap probes of the path follower: does the robot's centre, moving through some points,
enter collision?

One rule for every probe, Nav2 RPP's: from a cell below inscribed cost, any inscribed or lethal
cell on the way is a collision. A robot already in inscribed cost (a recovery pushed it there,
or the map grew round it) may only move so that it leaves it: a lethal cell on the way, or a way
that never leaves inscribed cost, is a collision. Unknown cells count as free when the costmap
lets planners cross them. Points are sampled every half cell; points outside the grid are
skipped, and a probe with no point inside the grid is clear.

The kernels run once or twice per robot per control cycle, so they are compiled (numba): the
same probes in numpy cost about 30 us each, mostly call overhead.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numba
import numpy as np

from fleetd.core.costmap.values import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)
from fleetd.core.grid_kernels import cell_of

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap
    from fleetd.core.geometry import Pose2D

_INSCRIBED = INSCRIBED_INFLATED_OBSTACLE
_LETHAL = LETHAL_OBSTACLE
_UNKNOWN = NO_INFORMATION


@numba.njit(cache=True, nogil=True)
def _cell_cost(cost, origin_x, origin_y, resolution, x, y):
    """Cost of the cell holding (x, y) (m), or -1 outside the grid."""
    row, col = cell_of(x, y, origin_x, origin_y, resolution)
    if 0 <= row < cost.shape[0] and 0 <= col < cost.shape[1]:
        return int(cost[row, col])
    return -1


@numba.njit(cache=True, nogil=True)
def _start_in_inscribed(cost, origin_x, origin_y, resolution, x, y):
    """Whether the robot at (x, y) already stands in inscribed or lethal cost (unknown and
    outside the grid count as not)."""
    here = _cell_cost(cost, origin_x, origin_y, resolution, x, y)
    return here >= _INSCRIBED and here != _UNKNOWN


@numba.njit(cache=True, nogil=True)
def _walk_collides(
    cost, origin_x, origin_y, resolution, unknown_traversable, start_inscribed, xs, ys
):
    """The module's rule over the points ``(xs[k], ys[k])``."""
    inside = 0
    blocked = 0
    for k in range(xs.shape[0]):
        value = _cell_cost(cost, origin_x, origin_y, resolution, xs[k], ys[k])
        if value < 0:
            continue
        if unknown_traversable and value == _UNKNOWN:
            value = 0
        inside += 1
        if value >= _INSCRIBED:
            if not start_inscribed or value >= _LETHAL:
                return True
            blocked += 1
    return inside > 0 and blocked == inside


@numba.njit(cache=True, nogil=True)
def _arc_points(x, y, theta, linear, angular, travel, step):
    """Points every ``step`` (m) along the arc the command (linear, angular) drives from
    (x, y, theta), ``travel`` (m) long, backwards when ``linear`` < 0."""
    count = max(2, math.ceil(travel / step))
    xs = np.empty(count)
    ys = np.empty(count)
    sign = 1.0 if linear > 0 else -1.0
    for k in range(count):
        arc = travel * (k + 1) / count * sign
        if abs(angular) < 1e-6:
            xs[k] = x + arc * math.cos(theta)
            ys[k] = y + arc * math.sin(theta)
        else:
            radius = linear / angular
            heading = theta + arc / radius
            xs[k] = x + radius * (math.sin(heading) - math.sin(theta))
            ys[k] = y - radius * (math.cos(heading) - math.cos(theta))
    return xs, ys


@numba.njit(cache=True, nogil=True)
def _chord_points(x0, y0, x1, y1, step):
    """Points every ``step`` (m) or less along the segment from (x0, y0) to (x1, y1), the
    start excluded and the end included."""
    count = max(2, math.ceil(math.hypot(x1 - x0, y1 - y0) / step))
    xs = np.empty(count)
    ys = np.empty(count)
    for k in range(count):
        fraction = (k + 1) / count
        xs[k] = x0 + fraction * (x1 - x0)
        ys[k] = y0 + fraction * (y1 - y0)
    return xs, ys


@numba.njit(cache=True, nogil=True)
def _arc_kernel(
    cost, origin_x, origin_y, resolution, unknown_traversable, x, y, theta, linear, angular, travel
):
    start_inscribed = _start_in_inscribed(cost, origin_x, origin_y, resolution, x, y)
    xs, ys = _arc_points(x, y, theta, linear, angular, travel, 0.5 * resolution)
    return _walk_collides(
        cost, origin_x, origin_y, resolution, unknown_traversable, start_inscribed, xs, ys
    )


@numba.njit(cache=True, nogil=True)
def _furthest_visible_kernel(
    cost, origin_x, origin_y, resolution, unknown_traversable, x, y, points, last
):
    start_inscribed = _start_in_inscribed(cost, origin_x, origin_y, resolution, x, y)
    step = 0.5 * resolution
    for index in range(last, -1, -1):
        xs, ys = _chord_points(x, y, points[index, 0], points[index, 1], step)
        if not _walk_collides(
            cost, origin_x, origin_y, resolution, unknown_traversable, start_inscribed, xs, ys
        ):
            return index
    return -1


def arc_collides(
    costmap: Costmap, pose: Pose2D, linear: float, angular: float, travel_m: float
) -> bool:
    """Whether driving (linear m/s, angular rad/s) from ``pose`` for ``travel_m`` of path
    brings the robot's centre into collision, by the module's rule.

    Parameters
    ----------
    costmap : Costmap
        Costmap in the frame of ``pose``.
    pose : Pose2D
        Start of the arc.
    linear, angular : float
        The command; only the sign of ``linear`` and the radius ``linear / angular`` matter.
    travel_m : float
        Length of the arc checked, m (> 0).

    Returns
    -------
    bool
    """
    return bool(
        _arc_kernel(
            *_kernel_args(costmap, pose), pose.theta, float(linear), float(angular), float(travel_m)
        )
    )


def furthest_visible(costmap: Costmap, pose: Pose2D, points_xy: np.ndarray, last: int) -> int:
    """Index of the furthest of ``points_xy[: last + 1]`` that a straight line from the robot
    reaches without collision, by the module's rule; -1 when none does.

    Parameters
    ----------
    costmap : Costmap
        Costmap in the frame of ``pose``.
    pose : Pose2D
        Where the robot stands.
    points_xy : (N, 2) float64
        Candidate points (m), in order of preference from the last one down.
    last : int
        Index of the first candidate tried (< N).

    Returns
    -------
    int
    """
    points = np.ascontiguousarray(points_xy, dtype=np.float64)
    return int(_furthest_visible_kernel(*_kernel_args(costmap, pose), points, int(last)))


def _kernel_args(costmap: Costmap, pose: Pose2D) -> tuple:
    """The leading arguments of every kernel: the grid, its geometry, whether unknown cells
    are free, and the robot's position."""
    spec = costmap.spec
    return (
        costmap.cost,
        spec.origin_x,
        spec.origin_y,
        spec.resolution,
        costmap.unknown_traversable,
        pose.x,
        pose.y,
    )
