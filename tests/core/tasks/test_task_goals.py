"""Goal checks at submission: numbers, map bounds, walls; unknown space is accepted."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.grid import GridSpec
from fleetd.core.tasks import TaskError, check_goal
from fleetd.core.world.occupancy_map import OccupancyMap

BOUNDS = GridSpec(0.1, -5.0, -5.0, 100, 100)


def _known_map() -> OccupancyMap:
    occupancy = np.full((50, 50), -1, dtype=np.int8)
    occupancy[:, :25] = 0
    occupancy[10:20, 10:12] = 100
    return OccupancyMap(occupancy, GridSpec(0.1, -2.5, -2.5, 50, 50))


def test_free_and_unknown_goals_inside_the_map_are_accepted():
    check_goal(-2.0, -2.0, BOUNDS, _known_map())
    check_goal(1.0, 0.0, BOUNDS, _known_map())  # unknown cell of the known map
    check_goal(4.0, 4.0, BOUNDS, _known_map())  # beyond the known map, inside the world


@pytest.mark.parametrize(
    ("x", "y", "code", "text"),
    [
        (5.5, 0.0, 304, "outside the map"),
        (0.0, -5.01, 304, "outside the map"),
        (-1.45, -1.25, 306, "inside a wall"),
    ],
)
def test_goals_outside_or_in_walls_are_refused_with_nav2_codes(x, y, code, text):
    with pytest.raises(TaskError, match=text) as raised:
        check_goal(x, y, BOUNDS, _known_map())
    assert (raised.value.field, raised.value.code) == ("goal", code)


@pytest.mark.parametrize(("x", "y", "field"), [(math.nan, 0.0, "x"), (0.0, -math.inf, "y")])
def test_non_finite_goals_name_the_coordinate(x, y, field):
    with pytest.raises(TaskError, match="must be finite") as raised:
        check_goal(x, y, BOUNDS)
    assert raised.value.field == field
