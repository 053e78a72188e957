"""Regulated pure pursuit round a wall's end: the robot follows the bend, it does not stall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.layered import LayeredCostmap
from fleetd.core.costmap.values import INSCRIBED_INFLATED_OBSTACLE
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec
from fleetd.core.navigation.controller import FollowStatus, RegulatedPurePursuit
from fleetd.core.world.occupancy_map import OccupancyMap

RES = 0.05
DT = 0.1
CLEARANCE_M = 0.13  # centre to wall face: inside the inflation, outside the inscribed radius


def wall_end_costmap():
    """An east-west wall ending at x = 0 (its face at y = 0.05) and a north-south wall 0.45 m
    west of its end: the gap between them is barely wider than the robot."""
    spec = GridSpec(RES, -2.0, -2.0, 80, 80)
    rows, cols = np.indices((spec.height, spec.width))
    x, y = spec.cell_to_world(rows, cols)
    solid = ((np.abs(y) < 0.05) & (x > 0.0)) | ((x > -0.55) & (x < -0.45))
    world = OccupancyMap.from_solid(solid, spec)
    layered = LayeredCostmap(spec, inflation_layer=InflationLayer(0.105, 0.45, 3.0))
    layered.update_from_map(world.occupancy, spec)
    return layered.costmap()


def bend_path() -> np.ndarray:
    """West along the wall's north face, then south round its end, both 0.13 m off the walls."""
    corner = (-CLEARANCE_M, 0.05 + CLEARANCE_M)
    west = np.column_stack([np.linspace(1.5, corner[0], 40), np.full(40, corner[1])])
    south = np.column_stack([np.full(40, corner[0]), np.linspace(corner[1], -1.5, 40)])
    return np.vstack([west, south[1:]])


def follow(controller, costmap, pose: Pose2D, limit_steps: int = 900):
    """Drive a unicycle with the controller's commands; return the statuses and worst cost."""
    statuses, worst = [], 0
    for _ in range(limit_steps):
        output = controller.compute(pose, costmap, DT)
        statuses.append(output.status)
        if output.status is not FollowStatus.FOLLOWING:
            break
        heading = pose.theta + 0.5 * output.angular * DT
        pose = Pose2D(
            pose.x + output.linear * DT * math.cos(heading),
            pose.y + output.linear * DT * math.sin(heading),
            pose.theta + output.angular * DT,
        )
        row, col = costmap.spec.world_to_cell(pose.x, pose.y)
        worst = max(worst, int(costmap.cost[row, col]))
    return statuses, worst, pose


@pytest.mark.parametrize(
    "start_heading", [math.pi, -0.75 * math.pi], ids=["along-the-wall", "cutting-the-corner"]
)
def test_path_round_a_wall_end_is_followed_to_its_end(start_heading):
    costmap = wall_end_costmap()
    path = bend_path()
    rows, cols = costmap.spec.world_to_cell(path[:, 0], path[:, 1])
    assert costmap.cost[rows, cols].max() < INSCRIBED_INFLATED_OBSTACLE  # the path is passable
    controller = RegulatedPurePursuit()
    controller.set_path(path)
    start = Pose2D(0.4, 0.05 + CLEARANCE_M, start_heading)
    statuses, worst, end = follow(controller, costmap, start)
    assert statuses[-1] is FollowStatus.ARRIVED, statuses[-5:]
    assert FollowStatus.BLOCKED not in statuses
    assert worst < INSCRIBED_INFLATED_OBSTACLE  # it never cut the corner
    assert math.hypot(end.x - path[-1, 0], end.y - path[-1, 1]) <= 0.15


def test_a_wall_across_the_path_still_blocks():
    costmap = wall_end_costmap()
    # straight south through the wall: no visible carrot, no arc, the controller must stop
    path = np.column_stack([np.full(40, 1.0), np.linspace(0.6, -1.0, 40)])
    controller = RegulatedPurePursuit()
    controller.set_path(path)
    statuses, worst, _ = follow(controller, costmap, Pose2D(1.0, 0.6, -math.pi / 2))
    assert statuses[-1] is FollowStatus.BLOCKED
    assert worst < INSCRIBED_INFLATED_OBSTACLE
