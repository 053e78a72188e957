"""Costmap filters: keepout zones, speed zones and lanes, as planners and allocation see them."""

from __future__ import annotations

import numpy as np
import pytest

from fleetd.core.costmap.filters import (
    EXEMPT_ZONE_COST,
    CostmapFilters,
    SpeedZone,
    polygon_mask,
    polyline_mask,
)
from fleetd.core.costmap.values import LETHAL_OBSTACLE, Costmap
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.tasks.allocation import TaskOffer, allocate_tasks
from plugins_builtin.astar import AStarPlanner
from plugins_builtin.hungarian import HungarianAllocator

SPEC = GridSpec(0.1, 0.0, 0.0, 100, 60)  # 10 m x 6 m, open
BLOCK = ((4.0, 0.0), (6.0, 0.0), (6.0, 4.5), (4.0, 4.5))  # a keepout wall with a gap at the top


def test_polygon_mask_takes_the_cells_whose_centres_are_inside():
    mask = polygon_mask(np.array([(1.0, 1.0), (2.0, 1.0), (2.0, 2.0), (1.0, 2.0)]), SPEC)
    assert mask.sum() == 100
    rows, cols = np.nonzero(mask)
    assert (rows.min(), rows.max(), cols.min(), cols.max()) == (10, 19, 10, 19)
    triangle = polygon_mask(np.array([(0.0, 0.0), (4.0, 0.0), (0.0, 4.0)]), SPEC)
    assert triangle[5, 5] and not triangle[35, 35]
    assert abs(int(triangle.sum()) - 800) <= 40  # half of 4 m x 4 m at 0.1 m cells


def test_polyline_mask_is_a_band_of_the_lane_width():
    band = polyline_mask(np.array([(1.0, 3.0), (9.0, 3.0)]), 0.8, SPEC)
    column = band[:, 50]
    assert column.sum() in (8, 9)
    assert column[30]


def test_apply_makes_keepout_lethal_raises_off_lane_cost_and_can_exempt_a_zone():
    filters = CostmapFilters(keepout=(BLOCK,), lanes=(((0.5, 5.0), (9.5, 5.0)),), off_lane_cost=60)
    cost = np.zeros(SPEC.shape, dtype=np.uint8)
    cost[0, 0] = 253
    filtered = filters.apply(cost, SPEC)
    assert filtered[10, 50] == LETHAL_OBSTACLE  # inside the block
    assert filtered[50, 20] == 0  # on the lane
    assert filtered[20, 20] == 60  # off the lane
    assert filtered[0, 0] == 253  # obstacles keep their cost
    opened = filters.apply(cost, SPEC, exempt=frozenset({0}))
    assert opened[10, 50] == EXEMPT_ZONE_COST


def test_plans_go_around_keepout_zones_and_along_lanes():
    free = Costmap(np.zeros(SPEC.shape, dtype=np.uint8), SPEC, unknown_traversable=False)
    start, goal = Pose2D(1.0, 1.0), Pose2D(9.0, 1.0)
    planner = AStarPlanner({})
    direct = planner.plan(free, start, goal)
    blocked = CostmapFilters(keepout=(BLOCK,))
    around = planner.plan(Costmap(blocked.apply(free.cost, SPEC), SPEC), start, goal)
    assert direct.ok and around.ok
    assert around.length_m > direct.length_m + 3.0  # up over the block and back down
    rows, cols = SPEC.world_to_cell(around.path_xy[:, 0], around.path_xy[:, 1])
    assert not polygon_mask(np.array(BLOCK), SPEC)[rows, cols].any()

    lane = ((1.0, 3.0), (9.0, 3.0))
    laned = CostmapFilters(lanes=(((1.0, 1.0), (1.0, 3.0), (9.0, 3.0), (9.0, 1.0)),))
    on_lane = planner.plan(Costmap(laned.apply(free.cost, SPEC), SPEC), start, goal)
    band = polyline_mask(np.array(lane), 0.8, SPEC)
    rows, cols = SPEC.world_to_cell(on_lane.path_xy[:, 0], on_lane.path_xy[:, 1])
    direct_rows, direct_cols = SPEC.world_to_cell(direct.path_xy[:, 0], direct.path_xy[:, 1])
    assert band[rows, cols].mean() > 0.5 > band[direct_rows, direct_cols].mean()


def test_allocation_prices_tasks_around_keepout_zones():
    free = Costmap(np.zeros(SPEC.shape, dtype=np.uint8), SPEC, unknown_traversable=False)
    blocked = Costmap(CostmapFilters(keepout=(BLOCK,)).apply(free.cost, SPEC), SPEC)
    robots = {"bot0": Pose2D(1.0, 1.0)}
    task = [TaskOffer(1, 9.0, 1.0)]
    open_cost = allocate_tasks(free, robots, task, HungarianAllocator({})).matches[0].distance_m
    fenced = allocate_tasks(blocked, robots, task, HungarianAllocator({})).matches[0].distance_m
    assert fenced > open_cost + 3.0


def test_zone_lookups_and_validation():
    filters = CostmapFilters(
        keepout=(BLOCK,),
        speed_zones=(SpeedZone(((0.0, 0.0), (3.0, 0.0), (3.0, 3.0), (0.0, 3.0)), 0.1),),
    )
    assert filters.keepout_at(5.0, 1.0) == 0 and filters.keepout_at(5.0, 5.0) is None
    assert filters.speed_limit_at(1.0, 1.0) == 0.1 and filters.speed_limit_at(5.0, 5.0) is None
    with pytest.raises(ValueError, match="keepout zone 0 needs at least 3 vertices"):
        CostmapFilters(keepout=(((0.0, 0.0), (1.0, 1.0)),))
    with pytest.raises(ValueError, match="speed zone 0"):
        CostmapFilters(speed_zones=(SpeedZone(BLOCK, 0.0),))
