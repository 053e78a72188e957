"""Tests for the layered costmap: layer combination, re-alignment and caching."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import fleetd
from fleetd.core.costmap.inflation_layer import InflationLayer
from fleetd.core.costmap.layered import CostmapError, LayeredCostmap
from fleetd.core.costmap.obstacle_layer import ObstacleLayer
from fleetd.core.costmap.values import (
    FREE_SPACE,
    INSCRIBED_INFLATED_OBSTACLE,
    LETHAL_OBSTACLE,
    NO_INFORMATION,
)
from fleetd.core.geometry import Pose2D
from fleetd.core.grid import GridSpec

SPEC = GridSpec(0.05, -2.0, -2.0, 80, 80)
POSE = Pose2D(0.012, 0.013, 0.0)


def room_map() -> np.ndarray:
    """Known free 2 m square with a wall at x = 1.0..1.05 m, unknown around it."""
    occupancy = np.full(SPEC.shape, -1, dtype=np.int8)
    occupancy[20:60, 20:60] = 0
    occupancy[20:60, 60] = 100
    return occupancy


def cost_at(costmap_cost: np.ndarray, x: float, y: float) -> int:
    row, col = SPEC.world_to_cell(x, y)
    return int(costmap_cost[row, col])


def test_before_any_map_everything_is_unknown() -> None:
    layered = LayeredCostmap(SPEC)
    costmap = layered.costmap()
    assert (costmap.cost == NO_INFORMATION).all()
    assert costmap.spec == SPEC
    assert costmap.unknown_traversable and costmap.unknown_cost == 30


def test_static_map_is_inflated() -> None:
    layered = LayeredCostmap(SPEC)
    layered.update_from_map(room_map(), SPEC)
    cost = layered.costmap().cost
    assert cost_at(cost, 1.02, 0.0) == LETHAL_OBSTACLE
    assert cost_at(cost, 0.93, 0.0) == INSCRIBED_INFLATED_OBSTACLE
    assert 0 < cost_at(cost, 0.7, 0.0) < INSCRIBED_INFLATED_OBSTACLE
    assert cost_at(cost, 0.0, 0.0) == FREE_SPACE
    assert cost_at(cost, -1.5, -1.5) == NO_INFORMATION
    # Unknown cells right behind the wall take the inscribed cost, farther ones stay unknown.
    assert cost_at(cost, 1.12, 0.0) == INSCRIBED_INFLATED_OBSTACLE
    assert cost_at(cost, 1.4, 0.0) == NO_INFORMATION


def test_obstacles_combine_with_nav2_update_with_max() -> None:
    layered = LayeredCostmap(SPEC)
    layered.update_from_map(room_map(), SPEC)
    # A return inside known free space, one in unknown space, one clearing through the wall.
    layered.update_from_scan(
        POSE, np.array([0.5, 1.4, 1.6]), np.array([math.pi / 2, math.pi, 0.0]), 0.1, 3.5
    )
    cost = layered.costmap().cost
    assert cost_at(cost, POSE.x, POSE.y + 0.5001) == LETHAL_OBSTACLE
    assert cost_at(cost, POSE.x - 1.4001, POSE.y) == LETHAL_OBSTACLE, "a mark in unknown space"
    assert cost_at(cost, POSE.x + 1.02, POSE.y) == LETHAL_OBSTACLE, "clearing keeps map walls"
    # Laser-cleared cells the map still calls unknown become free (the master takes the
    # obstacle layer's FREE_SPACE over NO_INFORMATION), as in Nav2.
    assert layered.static_layer.cost is not None
    assert cost_at(layered.static_layer.cost, POSE.x - 1.2, POSE.y) == NO_INFORMATION
    assert cost_at(layered.master(), POSE.x - 1.2, POSE.y) == FREE_SPACE

    layered.clear_obstacles()
    cost = layered.costmap().cost
    assert cost_at(cost, POSE.x, POSE.y + 0.5001) == FREE_SPACE
    assert cost_at(cost, POSE.x - 1.4001, POSE.y) == NO_INFORMATION


def test_growing_map_realigns_the_obstacle_layer() -> None:
    layered = LayeredCostmap(SPEC)
    layered.update_from_map(room_map(), SPEC)
    layered.update_from_scan(POSE, np.array([0.5]), np.array([math.pi / 2]), 0.1, 3.5)
    grown = GridSpec(0.05, -4.0, -3.0, 140, 120)
    occupancy = np.full(grown.shape, -1, dtype=np.int8)
    occupancy[20:100, 40:120] = 0
    layered.update_from_map(occupancy, grown)
    assert layered.spec == grown and layered.obstacle_layer.spec == grown
    cost = layered.costmap().cost
    assert cost.shape == (120, 140)
    row, col = grown.world_to_cell(POSE.x, POSE.y + 0.5001)
    assert cost[row, col] == LETHAL_OBSTACLE
    with pytest.raises(CostmapError, match="whole number of cells"):
        layered.update_from_map(occupancy, GridSpec(0.05, -4.01, -3.0, 140, 120))
    with pytest.raises(CostmapError, match="does not match"):
        layered.update_from_map(occupancy[:-1], grown)


def test_costmap_is_cached_read_only_and_refreshed_on_updates() -> None:
    layered = LayeredCostmap(
        SPEC,
        obstacle_layer=ObstacleLayer(GridSpec(0.05, -1.0, -1.0, 10, 10)),
        inflation_layer=InflationLayer(0.1, 0.3, 5.0),
        unknown_traversable=False,
        unknown_cost=50,
    )
    assert layered.obstacle_layer.spec == SPEC
    layered.update_from_map(room_map(), SPEC)
    first = layered.costmap()
    assert layered.costmap() is first
    assert not first.cost.flags.writeable
    assert not first.unknown_traversable and first.unknown_cost == 50
    layered.update_from_scan(POSE, np.array([0.5]), np.array([0.0]), 0.1, 3.5)
    second = layered.costmap()
    assert second is not first
    assert cost_at(second.cost, POSE.x + 0.5001, POSE.y) == LETHAL_OBSTACLE
    assert cost_at(first.cost, POSE.x + 0.5001, POSE.y) == FREE_SPACE
    with pytest.raises(CostmapError, match="unknown_cost"):
        LayeredCostmap(SPEC, unknown_cost=253)


def test_core_modules_import_without_daemon_or_gui_dependencies() -> None:
    code = (
        "import sys, fleetd.core.costmap.layered, fleetd.core.mapping\n"
        "bad = [m for m in ('pybullet', 'ompl', 'pluggy', 'textual', 'aiosqlite')"
        " if m in sys.modules]\n"
        "print(','.join(bad))\n"
    )
    repo_root = Path(fleetd.__file__).resolve().parent.parent
    env = {**os.environ, "PYTHONPATH": str(repo_root)}
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env
    )
    assert result.stdout.strip() == ""
