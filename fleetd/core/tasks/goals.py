"""Checks a navigation goal must pass before it enters the queue."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from fleetd.core.planning.result import PlanStatus
from fleetd.core.tasks.model import TaskError
from fleetd.core.world.occupancy_map import DEFAULT_OCCUPIED_THRESH

if TYPE_CHECKING:
    from fleetd.core.grid import GridSpec
    from fleetd.core.world.occupancy_map import OccupancyMap


def check_finite_goal(x: float, y: float) -> None:
    """Raise :class:`TaskError` unless both goal coordinates are finite numbers (m)."""
    for field, value in (("x", x), ("y", y)):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise TaskError(field, f"must be a number in metres, got {value!r}")
        if not math.isfinite(value):
            raise TaskError(field, f"must be finite, got {value!r}")


def check_goal(x: float, y: float, bounds: GridSpec, known: OccupancyMap | None = None) -> None:
    """Refuse a goal that is not a number, lies outside the map or inside a known wall.

    A goal in unknown space is accepted: the map may still grow to reach it.

    Parameters
    ----------
    x, y : float
        Goal position in the shared map frame, m.
    bounds : GridSpec
        The area robots can ever reach (the world's extent).
    known : OccupancyMap or None
        The map built so far, in the same frame; its occupied cells are walls.

    Raises
    ------
    TaskError
        Naming the coordinate or the goal, with code 304 (GOAL_OUTSIDE_MAP) or
        306 (GOAL_OCCUPIED) for map problems.
    """
    check_finite_goal(x, y)
    if not bounds.contains_point(x, y):
        x_min, x_max, y_min, y_max = bounds.extent
        raise TaskError(
            "goal",
            f"({x:.3f}, {y:.3f}) lies outside the map, which spans x in [{x_min:.2f}, "
            f"{x_max:.2f}] m and y in [{y_min:.2f}, {y_max:.2f}] m",
            int(PlanStatus.GOAL_OUTSIDE_MAP),
        )
    if known is None or not known.spec.contains_point(x, y):
        return
    row, col = known.spec.world_to_cell(x, y)
    if known.occupancy[row, col] >= DEFAULT_OCCUPIED_THRESH:
        raise TaskError(
            "goal",
            f"({x:.3f}, {y:.3f}) lies inside a wall of the map (cell row {int(row)}, "
            f"col {int(col)} is occupied)",
            int(PlanStatus.GOAL_OCCUPIED),
        )
