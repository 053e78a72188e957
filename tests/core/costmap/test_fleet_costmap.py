"""The fleet's shared static costmap and each robot's local layers."""

from __future__ import annotations

import numpy as np

from fleetd.core.costmap.fleet_costmap import RobotCostmap, StaticCostmap, novel_returns
from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.obstacle_layer import ObstacleLayer
from fleetd.core.costmap.static_layer import StaticLayer
from fleetd.core.costmap.values import (
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec

SPEC = GridSpec(0.05, -5.0, -5.0, 200, 200)


def room() -> np.ndarray:
    occupancy = np.zeros(SPEC.shape, dtype=np.int8)
    occupancy[:, :4] = 100
    occupancy[150:, :] = -1
    return occupancy


def static_costmap():
    static = StaticCostmap(StaticLayer(), InflationLayer(0.105, 0.5, 3.0))
    return static, static.update_from_map(room(), SPEC)


def robot_costmap():
    layer = ObstacleLayer(SPEC, obstacle_max_range_m=3.0, mark_ttl_s=5.0)
    return RobotCostmap(layer, InflationLayer(0.105, 0.5, 3.0))


def cost_at(costmap, x, y):
    return int(costmap.cost[SPEC.world_to_cell(x, y)])


def test_static_costmap_inflates_the_map_once_and_is_read_only():
    _, costmap = static_costmap()
    assert cost_at(costmap, -4.9, 0.0) == LETHAL_OBSTACLE
    assert cost_at(costmap, -4.75, 0.0) == INSCRIBED_INFLATED_OBSTACLE
    assert 0 < cost_at(costmap, -4.5, 0.0) < INSCRIBED_INFLATED_OBSTACLE
    assert cost_at(costmap, 0.0, 0.0) == 0
    assert cost_at(costmap, 0.0, 3.0) == NO_INFORMATION
    assert not costmap.cost.flags.writeable


def test_other_robots_become_inflated_obstacles_near_the_robot_only():
    _, static = static_costmap()
    local = robot_costmap()
    composed = local.compose(static, (0.0, 0.0), [(1.0, 0.0), (4.5, -4.5)])
    # the other robot's body plus a 0.1 m margin is lethal, then the usual inflation
    assert cost_at(composed, 1.0, 0.0) == LETHAL_OBSTACLE
    assert cost_at(composed, 1.0 + 0.18, 0.0) == LETHAL_OBSTACLE
    assert cost_at(composed, 1.0 + 0.28, 0.0) == INSCRIBED_INFLATED_OBSTACLE
    assert 0 < cost_at(composed, 1.0 + 0.5, 0.0) < INSCRIBED_INFLATED_OBSTACLE
    assert cost_at(composed, 4.5, -4.5) == 0  # outside the local window
    assert cost_at(static, 1.0, 0.0) == 0  # the shared costmap is untouched
    assert local.compose(static, (0.0, 0.0), []) is static


def test_lidar_marks_are_inflated_and_unknown_cells_only_take_lethal_costs():
    _, static = static_costmap()
    local = robot_costmap()
    angles = np.array([0.0, np.pi / 2])
    ranges = np.array([1.5, 2.7])  # one hit in free space, one in unknown space (y > 2.5)
    local.update_from_scan(Pose2D(0.0, 0.0, 0.0), ranges, angles, 0.1, 3.5, stamp_s=0.0)
    composed = local.compose(static, (0.0, 0.0), [])
    assert cost_at(composed, 1.52, 0.0) == LETHAL_OBSTACLE
    assert 0 < cost_at(composed, 1.52 + 0.3, 0.0) < INSCRIBED_INFLATED_OBSTACLE
    assert cost_at(composed, 0.0, 2.72) == LETHAL_OBSTACLE
    assert cost_at(composed, 0.0, 2.72 + 0.3) == NO_INFORMATION  # only lethal spills over
    assert cost_at(composed, 0.0, 2.72 + 0.1) == INSCRIBED_INFLATED_OBSTACLE
    # after the mark's time to live, a new scan near it expires it
    local.update_from_scan(Pose2D(0.0, 0.0, 0.0), ranges[:0], angles[:0], 0.1, 3.5, stamp_s=6.0)
    assert cost_at(local.compose(static, (0.0, 0.0), []), 1.52, 0.0) == 0


def test_with_the_static_map_only_unmapped_obstacles_are_marked():
    _, static = static_costmap()
    local = robot_costmap()
    pose = Pose2D(-3.0, 0.0, 0.0)
    wall = np.array([np.pi])  # the mapped west wall, 1.85 m behind the robot
    local.update_from_scan(pose, np.array([1.85]), wall, 0.1, 3.5, stamp_s=0.0, static=static)
    assert not (local.obstacle_layer.cost == LETHAL_OBSTACLE).any()
    # a box the map does not know is marked, and cleared once a later scan sees past it
    local.update_from_scan(pose, np.array([1.0]), np.array([0.0]), 0.1, 3.5, 1.0, static)
    assert cost_at(local.compose(static, (-3.0, 0.0), []), -1.98, 0.0) == LETHAL_OBSTACLE
    local.update_from_scan(pose, np.array([np.inf]), np.array([0.0]), 0.1, 3.5, 2.0, static)
    assert not (local.obstacle_layer.cost == LETHAL_OBSTACLE).any()


def test_novel_returns_are_the_ones_the_map_does_not_explain():
    _, static = static_costmap()
    pose = Pose2D(-3.0, 0.0, 0.0)
    # west wall (mapped), a box ahead (not mapped), nothing, a return in unknown space (north)
    angles = np.array([np.pi, 0.0, np.pi / 2, np.pi / 2])
    ranges = np.array([1.85, 1.0, np.inf, 3.0])
    novel = novel_returns(static, pose, ranges, angles, 3.5)
    np.testing.assert_array_equal(novel, [False, True, False, True])
