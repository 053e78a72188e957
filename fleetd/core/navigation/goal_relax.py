"""Moving a goal that landed on an obstacle to the nearest cell a robot can stop on."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE, NO_INFORMATION
from fleetd.core.geometry import Pose2D

if TYPE_CHECKING:
    from fleetd.core.costmap.values import Costmap


def nearest_passable(costmap: Costmap, goal: Pose2D, radius_m: float) -> Pose2D | None:
    """The goal itself if a robot may stop there, else the nearest such cell within a radius.

    Parameters
    ----------
    costmap : Costmap
        The costmap the robot plans on.
    goal : Pose2D
        The requested goal (its heading is kept).
    radius_m : float
        How far the goal may move, m.

    Returns
    -------
    Pose2D or None
        None when the goal is off the map or no cell within ``radius_m`` is passable.
    """
    spec = costmap.spec
    row, col = spec.world_to_cell(goal.x, goal.y)
    if not spec.contains(row, col):
        return None
    reach = math.ceil(radius_m / spec.resolution)
    rows = slice(max(0, int(row) - reach), min(spec.height, int(row) + reach + 1))
    cols = slice(max(0, int(col) - reach), min(spec.width, int(col) + reach + 1))
    window = costmap.cost[rows, cols]
    passable = window < INSCRIBED_INFLATED_OBSTACLE
    if costmap.unknown_traversable:
        passable |= window == NO_INFORMATION
    if passable[int(row) - rows.start, int(col) - cols.start]:
        return goal
    cell_rows, cell_cols = np.nonzero(passable)
    if len(cell_rows) == 0:
        return None
    x, y = spec.cell_to_world(cell_rows + rows.start, cell_cols + cols.start)
    distance = np.hypot(x - goal.x, y - goal.y)
    best = int(np.argmin(distance))
    if distance[best] > radius_m:
        return None
    return Pose2D(float(x[best]), float(y[best]), goal.theta)
