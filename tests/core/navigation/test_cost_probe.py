"""The path follower's costmap probes: one collision rule for arcs and straight lines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
    Costmap,
)
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.cost_probe import arc_collides, furthest_visible

RES = 0.05


def costmap_with(columns: dict[int, int], unknown_traversable: bool = True) -> Costmap:
    """A 2 m x 1 m costmap, free but for whole columns set to the given costs."""
    cost = np.full((20, 40), FREE_SPACE, dtype=np.uint8)
    for col, value in columns.items():
        cost[:, col] = value
    return Costmap(cost, GridSpec(RES, 0.0, 0.0, 40, 20), unknown_traversable)


def x_of(col: int) -> float:
    return (col + 0.5) * RES


EAST = Pose2D(x_of(5), 0.5, 0.0)


@pytest.mark.parametrize(
    ("value", "collides"),
    [(INSCRIBED_INFLATED_OBSTACLE, True), (LETHAL_OBSTACLE, True), (252, False)],
)
def test_from_free_space_inscribed_or_lethal_on_the_arc_collides(value, collides):
    costmap = costmap_with({10: value})
    assert arc_collides(costmap, EAST, 0.2, 0.0, 0.3) is collides
    # a wall 0.3 m ahead, beyond the 0.2 m checked, is no collision yet
    assert arc_collides(costmap, EAST, 0.2, 0.0, 0.2) is False
    # nor behind the robot unless it drives backwards
    assert arc_collides(costmap_with({0: value}), EAST, -0.2, 0.0, 0.3) is collides
    assert arc_collides(costmap_with({0: value}), EAST, 0.2, 0.0, 0.3) is False


def test_unknown_cells_collide_only_where_planners_may_not_cross_them():
    assert arc_collides(costmap_with({8: NO_INFORMATION}, True), EAST, 0.2, 0.0, 0.3) is False
    assert arc_collides(costmap_with({8: NO_INFORMATION}, False), EAST, 0.2, 0.0, 0.3) is True


def test_from_inscribed_cost_only_a_way_out_without_lethal_cells_is_clear():
    # the robot stands in an inscribed band, columns 3..7
    band = {col: INSCRIBED_INFLATED_OBSTACLE for col in range(3, 8)}
    assert arc_collides(costmap_with(band), EAST, 0.2, 0.0, 0.3) is False  # leaves it
    assert arc_collides(costmap_with(band), EAST, 0.2, 0.0, 0.1) is True  # stays in it
    with_wall = {**band, 10: LETHAL_OBSTACLE}
    assert arc_collides(costmap_with(with_wall), EAST, 0.2, 0.0, 0.3) is True


def test_a_turning_arc_is_followed_round_its_curve():
    # a quarter circle of radius 0.3 m to the left ends 0.3 m north of the robot
    north_wall = costmap_with({})
    north_wall.cost[17, :] = LETHAL_OBSTACLE  # y = 0.85..0.90
    quarter = 0.5 * math.pi * 0.3
    assert arc_collides(north_wall, EAST, 0.2, 0.2 / 0.3, quarter) is False  # ends at y = 0.8
    assert arc_collides(north_wall, EAST, 0.2, 0.2 / 0.3, quarter + 0.06) is True
    assert arc_collides(north_wall, EAST, 0.2, -0.2 / 0.3, quarter + 0.06) is False  # turns right


def test_probes_outside_the_grid_are_clear():
    off_map = Pose2D(-1.0, 0.5, math.pi)
    assert arc_collides(costmap_with({0: LETHAL_OBSTACLE}), off_map, 0.2, 0.0, 0.3) is False


def test_furthest_visible_point_is_the_last_one_no_wall_hides():
    costmap = costmap_with({})
    costmap.cost[0:12, 20] = LETHAL_OBSTACLE  # a wall from the bottom edge to y = 0.6
    # candidates along y = 0.3, then up past the wall's end and along y = 0.8
    points = np.array([[x_of(c), 0.3] for c in range(6, 18)] + [[x_of(c), 0.8] for c in (18, 25)])
    pose = Pose2D(x_of(5), 0.3, 0.0)
    assert furthest_visible(costmap, pose, points, len(points) - 1) == len(points) - 1
    # from further down the wall hides the high points: the last one before it is chosen
    pose_low = Pose2D(x_of(16), 0.1, 0.0)
    hidden = np.array([[x_of(16), 0.2], [x_of(17), 0.3], [x_of(25), 0.3]])
    assert furthest_visible(costmap, pose_low, hidden, 2) == 1
    assert furthest_visible(costmap, pose_low, hidden, 0) == 0
    blocked = np.array([[x_of(25), 0.1]])
    assert furthest_visible(costmap, pose_low, blocked, 0) == -1
